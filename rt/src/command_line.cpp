#include "vdcbus/support/command_line.hpp"

namespace vdc::support {

const char* version() noexcept { return VDCBUS_VERSION; }

void add_version_flag(CLI::App& app, const std::string& program) {
    app.set_version_flag("--version", program + " " + version());
}

std::optional<int> parse_command_line(CLI::App& app, int argc, const char* const* argv) {
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        // CLI11's own codes (105 for a failed check, 109 for an extra argument...) are not a
        // contract anybody scripts against; 0 and 2 are (can-utils, getopt programs).
        return app.exit(e) == 0 ? 0 : 2;
    }
    return std::nullopt;
}

}  // namespace vdc::support
