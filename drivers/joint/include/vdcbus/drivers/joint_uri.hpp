// The text of a joint URI (vdc-moduled --joint, docs/hardware.md): its scheme, and the
// arguments of the schemes built into every program. Pure: no I/O.
#pragma once
#include <string>
#include <string_view>

namespace vdc::drv {

struct JointUri {
    std::string scheme;  // before the first ':'
    std::string args;    // everything after it, for the scheme's factory
};

// True for a scheme name: a letter, then letters, digits, '+', '-' or '.'.
bool valid_joint_scheme(std::string_view scheme) noexcept;

// "plugin:lib.so:x=1" → {"plugin", "lib.so:x=1"}. Throws JointUriError saying what is wrong
// (no ':', an empty or malformed scheme); the caller adds the URI and the allowed forms.
JointUri split_joint_uri(std::string_view uri);

// sim:SHM_NAME → SHM_NAME: 1..255 characters, none of them '/' (a POSIX shared-memory name
// without its leading slash). Throws JointUriError otherwise.
std::string parse_sim_args(std::string_view args);

// plugin:PATH[:ARGS] → PATH (up to the first ':', so a path cannot contain one) and ARGS
// (the rest, "" without a second ':'). Throws JointUriError for an empty PATH.
struct PluginArgs {
    std::string path;
    std::string args;
};
PluginArgs parse_plugin_args(std::string_view args);

}  // namespace vdc::drv
