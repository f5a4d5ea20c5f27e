// The command-line habits every vdcbus program shares (README.md, "Command-line habits"):
// `--version` prints "PROGRAM VERSION" and exits 0, so does `--help` (its text); every usage
// error (an unknown option, a missing or malformed value, one out of its range) prints CLI11's
// message naming the option and exits 2. A program's own checks of its input exit 2 as well.
#pragma once
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

namespace vdc::support {

// The project's version (CMake's PROJECT_VERSION), the same in every program.
const char* version() noexcept;

// `--version` on `app`, printing "<program> <version>".
void add_version_flag(CLI::App& app, const std::string& program);

// Parses the command line. nullopt: go on. Otherwise the program returns this status now:
// 0 after --help or --version, 2 after a usage error (the message is printed either way).
std::optional<int> parse_command_line(CLI::App& app, int argc, const char* const* argv);

}  // namespace vdc::support
