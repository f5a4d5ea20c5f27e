#include "fault_plan.hpp"

#include <cmath>
#include <regex>
#include <stdexcept>

namespace vdc::hil {

ModuleKill parse_module_kill(const std::string& text, int modules, const std::string& option) {
    static const std::regex re("^([0-9]{1,2})@([0-9]+(\\.[0-9]*)?)$");
    std::smatch m;
    if (!std::regex_match(text, m, re))
        throw std::invalid_argument(option + " " + text + ": expected K@T (module K in 1.." +
                                    std::to_string(modules) + ", T seconds after the arm is enabled, e.g. 2@0.5)");
    ModuleKill k{std::stoi(m[1].str()), std::stod(m[2].str())};
    if (k.module < 1 || k.module > modules)
        throw std::invalid_argument(option + " " + text + ": module " + std::to_string(k.module) +
                                    " is not in 1.." + std::to_string(modules));
    return k;
}

}  // namespace vdc::hil
