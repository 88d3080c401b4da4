#pragma once
// The configuration file (TOML) and `--set key=value` overrides, the edge between files and the
// typed study::Config. Reading, writing back (TOML, and JSON for the record next to every result)
// and the documented configuration (configs/paper.toml is documented_toml(paper_config())) all walk
// the one description of each options struct (mskstab/fields.hpp).
#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "mskstab/study/config.hpp"

namespace mskstab::io {

using study::Config;
using study::paper_config;

// Input bounds of the reader (README, "Bad input and resource bounds"). A value sits at most
// kMaxNesting tables and arrays deep (key parts of headers and dotted keys, inline tables and arrays
// all count: configs/paper.toml needs 4), checked on the text before it is parsed, so that no
// input, however deep, reaches the parser's or the tables' recursion. A configuration file is at
// most kMaxConfigBytes long (the documented default is about 12 KB).
inline constexpr int kMaxNesting = 32;
inline constexpr std::size_t kMaxConfigBytes = std::size_t{16} << 20;

// Throws InputError when the TOML text nests a value deeper than kMaxNesting levels (below
// `base` levels it is read into), naming `source` and the line.
void check_nesting(std::string_view text, const std::string& source, int base = 0);

// A key renamed in mskstab 0.2 (docs/glossary.md). The old key (or table) still reads, with a
// warning naming the new one, until the next release; giving both is an error. A renamed table
// (design.force) moves with everything below it.
struct RenamedKey {
  std::string_view old_key, new_key;
};
std::span<const RenamedKey> renamed_keys();

// Where the reader's warnings go (an old key read under its new name); by default standard error,
// "warning: <text>".
using ConfigWarning = std::function<void(const std::string&)>;
void warn_on_stderr(const std::string& text);

// Reads the file (or the built-in default when empty), applies `key=value` overrides in order, and
// validates. Throws InputError with a message naming the key, the value and the rule.
Config load_config(const std::optional<std::filesystem::path>& file, const std::vector<std::string>& overrides = {},
                   const ConfigWarning& warn = warn_on_stderr);
Config config_from_toml_string(const std::string& text, const std::vector<std::string>& overrides = {},
                               const std::string& source = "<string>", const ConfigWarning& warn = warn_on_stderr);

// The configuration as TOML (every key) and as JSON (other non-finite numbers as null); a key whose
// +inf means "no limit" is left out of both.
std::string to_toml_string(const Config& config);
nlohmann::json to_json(const Config& config);
// The configuration as TOML with every key documented: meaning, unit and rule.
std::string documented_toml(const Config& config);
// The options a command takes beside --config and --set, each of which sets one field: --controller
// (controller.kind), --over (basin.over), --solver (design.solver), --algorithm
// (design.nlopt.algorithm), --sample (solver.sample). Python's keyword arguments of the same names
// are these too: one table for both.
struct CommandOptions {
  std::optional<std::string> controller, over, solver, algorithm;
  std::optional<double> sample;
};
// Sets the fields the options give and validates the configuration again. A bad name throws
// InputError naming the option as `prefix` + its name spells it ("--controller", or "controller").
void apply_command_options(Config& c, const CommandOptions& o, const std::string& prefix = "--");

// The configuration reference in Markdown, section by section: key, default, unit, rule, meaning
// (docs/configuration.md is its output for the default configuration).
std::string configuration_reference(const Config& config);
// Every key and section of a configuration, dotted ("controller.fbff.kp", "arm.links"), in the
// order of the reference; an array of tables' element keys under its own path ("arm.links.length").
struct ConfigKey {
  enum Kind { Section, ArrayOfTables, Field };
  std::string key;
  Kind kind = Field;
};
std::vector<ConfigKey> configuration_keys();
// The known key (or keys, "a or b") that an unknown key most likely meant; empty when none is close.
std::string suggest_key(std::string_view unknown);

}  // namespace mskstab::io
