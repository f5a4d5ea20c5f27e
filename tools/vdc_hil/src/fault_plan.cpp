#include "fault_plan.hpp"

#include <regex>
#include <stdexcept>

#include "vdcbus/support/number_field.hpp"

namespace vdc::hil {

ModuleKill parse_module_kill(const std::string& text, int modules, const std::string& option) {
    static const std::regex re("^([0-9]{1,2})@([0-9]+(\\.[0-9]*)?)$");
    std::smatch m;
    if (!std::regex_match(text, m, re))
        throw std::invalid_argument(option + " " + text + ": expected K@T (module K in 1.." +
                                    std::to_string(modules) + ", T seconds after the arm is enabled, e.g. 2@0.5)");
    // The pattern admits digits only; to_finite_double still refuses what would overflow (400 digits).
    const auto at = support::to_finite_double(m[2].str());
    if (!at)
        throw std::invalid_argument(option + " " + text + ": time " + m[2].str() + " is not " +
                                    std::string(support::kFiniteNumberForm));
    ModuleKill k{std::stoi(m[1].str()), *at};
    if (k.module < 1 || k.module > modules)
        throw std::invalid_argument(option + " " + text + ": module " + std::to_string(k.module) +
                                    " is not in 1.." + std::to_string(modules));
    return k;
}

}  // namespace vdc::hil
