#include "fault_plan.hpp"

#include <cmath>
#include <regex>
#include <stdexcept>

namespace vdc::hil {

DaemonKill parse_daemon_kill(const std::string& text, int modules) {
    static const std::regex re("^([0-9]{1,2})@([0-9]+(\\.[0-9]*)?)$");
    std::smatch m;
    if (!std::regex_match(text, m, re))
        throw std::invalid_argument("--kill-daemon " + text + ": expected K@T (module K in 1.." +
                                    std::to_string(modules) + ", T seconds after the arm is enabled, e.g. 2@0.5)");
    DaemonKill k{std::stoi(m[1].str()), std::stod(m[2].str())};
    if (k.module < 1 || k.module > modules)
        throw std::invalid_argument("--kill-daemon " + text + ": module " + std::to_string(k.module) +
                                    " is not in 1.." + std::to_string(modules));
    return k;
}

}  // namespace vdc::hil
