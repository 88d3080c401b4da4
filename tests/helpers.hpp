#pragma once
// Shared test helpers: seeded random configurations and matrix comparison that prints both sides.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Core>

#include "mskstab/error.hpp"
#include "mskstab/types.hpp"

namespace mskstab::test {

// Joint angles away from the singular configurations: theta1 in [-pi, pi], |sin theta2| >= 0.1.
inline std::vector<Vec2> random_configurations(int n, unsigned seed = 12345) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> t1(-M_PI, M_PI), t2(0.1, M_PI - 0.1), sign(-1, 1);
  std::vector<Vec2> out;
  for (int i = 0; i < n; ++i) out.emplace_back(t1(rng), (sign(rng) < 0 ? -1 : 1) * t2(rng));
  return out;
}

template <class A, class B>
::testing::AssertionResult MatricesNear(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b, double tol) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return ::testing::AssertionFailure() << "shape mismatch";
  const double err = (a - b).cwiseAbs().maxCoeff();
  if (err <= tol) return ::testing::AssertionSuccess();
  Eigen::IOFormat f(Eigen::FullPrecision);
  return ::testing::AssertionFailure() << "max abs difference " << err << " > " << tol << "\nA =\n"
                                       << a.format(f) << "\nB =\n"
                                       << b.format(f);
}

// Relative error of a against b, max-norm, with floor `scale` on the denominator.
template <class A, class B>
double relative_error(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b, double scale = 1e-12) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(b.cwiseAbs().maxCoeff(), scale);
}

inline std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A CSV as columns by header (units stripped: "t [s]" -> "t"); empty fields are NaN.
inline std::map<std::string, std::vector<double>> read_csv(const std::filesystem::path& p) {
  std::map<std::string, std::vector<double>> cols;
  std::vector<std::string> header;
  std::istringstream in(read_file(p));
  std::string line;
  for (bool first = true; std::getline(in, line); first = false) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream ls(line);
    while (std::getline(ls, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    if (first) {
      for (const auto& h : cells) header.push_back(h.substr(0, h.find(" [")));
      continue;
    }
    for (std::size_t i = 0; i < header.size(); ++i) {
      double v = std::nan("");  // empty or text: NaN
      if (i < cells.size() && !cells[i].empty()) {
        try {
          v = std::stod(cells[i]);
        } catch (const std::invalid_argument&) {}
      }
      cols[header[i]].push_back(v);
    }
  }
  return cols;
}

// A fresh, empty temporary directory for one test.
inline std::filesystem::path fresh_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("mskstab_test_" + name);
  std::filesystem::remove_all(dir);
  return dir;
}

// The larger of two errors, NaN if either is (std::max drops a NaN on its right: a "worst so far"
// must not). Matrices' errors: .cwiseAbs().maxCoeff<Eigen::PropagateNaN>().
inline double worst(double a, double b) { return std::isnan(a) || std::isnan(b) ? std::nan("") : std::max(a, b); }

// Expects `f` to throw InputError whose message contains every fragment.
template <class F>
void ExpectInputError(F&& f, std::initializer_list<std::string> fragments) {
  try {
    f();
    ADD_FAILURE() << "expected InputError";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    for (const auto& frag : fragments)
      EXPECT_NE(msg.find(frag), std::string::npos) << "message: " << msg << "\nmissing: " << frag;
  }
}

}  // namespace mskstab::test
