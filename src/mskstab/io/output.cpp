#include "mskstab/io/output.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "mskstab/error.hpp"

#ifndef MSKSTAB_PLOT_DIR
#define MSKSTAB_PLOT_DIR "scripts"
#endif
#ifndef MSKSTAB_PYTHON
#define MSKSTAB_PYTHON "/usr/bin/python3"
#endif
#ifndef MSKSTAB_VERSION
#define MSKSTAB_VERSION "0.0.0"
#endif

namespace mskstab::io {

namespace fs = std::filesystem;

void ensure_directory(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  require(!ec && fs::is_directory(dir), "Invalid output: --out {}; the directory cannot be created ({}).", dir.string(),
          ec.message());
}

void write_text(const fs::path& file, const std::string& text) {
  const fs::path tmp = file.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    require(out.good(), "Invalid output: {} cannot be written.", file.string());
    out << text;
    out.close();
    require(out.good(), "Invalid output: writing {} failed.", file.string());
  }
  fs::rename(tmp, file);
}

void write_json(const fs::path& file, const nlohmann::json& j) { write_text(file, j.dump(2) + "\n"); }

nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

Csv::Csv(std::vector<std::string> header) : columns_(header.size()) {
  for (std::size_t i = 0; i < header.size(); ++i) text_ += (i ? "," : "") + header[i];
  text_ += '\n';
}

Csv& Csv::row(const std::vector<double>& values) {
  MSKSTAB_DEMAND(values.size() == columns_);
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i) text_ += ',';
    if (std::isfinite(values[i])) text_ += fmt::format("{:.12g}", values[i]);
  }
  text_ += '\n';
  ++rows_;
  return *this;
}

Csv& Csv::row(std::initializer_list<double> values) { return row(std::vector<double>(values)); }

Csv& Csv::row(const std::vector<CsvCell>& cells) {
  MSKSTAB_DEMAND(cells.size() == columns_);
  for (std::size_t i = 0; i < cells.size(); ++i) {
    if (i) text_ += ',';
    if (const double* v = std::get_if<double>(&cells[i])) {
      if (std::isfinite(*v)) text_ += fmt::format("{:.12g}", *v);
    } else {
      const std::string& s = std::get<std::string>(cells[i]);
      MSKSTAB_DEMAND(s.find_first_of(",\"\n\r") == std::string::npos);
      text_ += s;
    }
  }
  text_ += '\n';
  ++rows_;
  return *this;
}

void Csv::write(const fs::path& file) const { write_text(file, text_); }

namespace {

std::string quote(const std::string& s) {
  std::string out(1, '\'');
  for (char c : s) {
    if (c == '\'')
      out.append("'\\''");
    else
      out.push_back(c);
  }
  out.push_back('\'');
  return out;
}

}  // namespace

bool plot(const std::string& command, const std::vector<std::string>& args) {
  const char* py = std::getenv("MSKSTAB_PYTHON");
  const char* dir = std::getenv("MSKSTAB_PLOT_DIR");
  std::vector<std::string> words{py ? py : MSKSTAB_PYTHON,
                                 (fs::path(dir ? dir : MSKSTAB_PLOT_DIR) / "plots.py").string(), command};
  words.insert(words.end(), args.begin(), args.end());
  std::string cmd;
  for (const auto& w : words) cmd.append(quote(w)).append(" ");
  cmd.append("2>&1");
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) {
    fmt::print(stderr, "warning: figures skipped: cannot start {}\n", cmd);
    return false;
  }
  std::string output;
  char buf[512];
  while (fgets(buf, sizeof buf, pipe)) output += buf;
  const int rc = pclose(pipe);
  if (rc != 0) {
    fmt::print(stderr, "warning: figures skipped ({} failed):\n{}\n", command, output);
    return false;
  }
  return true;
}

std::string version() { return MSKSTAB_VERSION; }

}  // namespace mskstab::io
