#include "vdcbus/drivers/joint_uri.hpp"

#include "vdcbus/drivers/joint_error.hpp"

namespace vdc::drv {
namespace {

bool letter(char c) noexcept { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); }
bool digit(char c) noexcept { return c >= '0' && c <= '9'; }

}  // namespace

bool valid_joint_scheme(std::string_view s) noexcept {
    if (s.empty() || !letter(s[0])) return false;
    for (const char c : s)
        if (!letter(c) && !digit(c) && c != '+' && c != '-' && c != '.') return false;
    return true;
}

JointUri split_joint_uri(std::string_view uri) {
    const std::size_t colon = uri.find(':');
    if (colon == std::string_view::npos) throw JointUriError("no scheme (a URI is SCHEME:ARGUMENTS)");
    const std::string_view scheme = uri.substr(0, colon);
    if (scheme.empty()) throw JointUriError("empty scheme before ':'");
    if (!valid_joint_scheme(scheme))
        throw JointUriError("malformed scheme '" + std::string(scheme) +
                            "' (a letter, then letters, digits, '+', '-' or '.')");
    return {std::string(scheme), std::string(uri.substr(colon + 1))};
}

std::string parse_sim_args(std::string_view args) {
    if (args.empty()) throw JointUriError("sim: needs the simulator's shared-memory name (sim:SHM_NAME)");
    if (args.size() > 255) throw JointUriError("sim: shared-memory name longer than 255 characters");
    if (args.find('/') != std::string_view::npos)
        throw JointUriError("sim: shared-memory name '" + std::string(args) +
                            "' contains '/' (give the name in /dev/shm, e.g. sim:vdc-sim-arm)");
    return std::string(args);
}

PluginArgs parse_plugin_args(std::string_view args) {
    const std::size_t colon = args.find(':');
    PluginArgs p{std::string(args.substr(0, colon)), colon == std::string_view::npos ? "" : std::string(args.substr(colon + 1))};
    if (p.path.empty()) throw JointUriError("plugin: needs the library's path (plugin:PATH.so[:ARGS])");
    return p;
}

}  // namespace vdc::drv
