#include "fault_plan.hpp"

#include <regex>
#include <stdexcept>

#include "vdcbus/support/number_field.hpp"

namespace vdc::hil {
namespace {

// The patterns admit digits only; to_finite_double still refuses what would overflow (400 digits).
double seconds(const std::string& field, const std::string& what, const std::string& option, const std::string& text) {
    const auto v = support::to_finite_double(field);
    if (!v)
        throw std::invalid_argument(option + " " + text + ": " + what + " " + field + " is not " +
                                    std::string(support::kFiniteNumberForm));
    return *v;
}

void check_module(int k, int modules, const std::string& option, const std::string& text) {
    if (k < 1 || k > modules)
        throw std::invalid_argument(option + " " + text + ": module " + std::to_string(k) + " is not in 1.." +
                                    std::to_string(modules));
}

unsigned stall_periods(const std::string& field, const std::string& option, const std::string& text) {
    const unsigned long n = field.size() > 6 ? kMaxStallPeriods + 1ul : std::stoul(field);
    if (n < 1 || n > kMaxStallPeriods)
        throw std::invalid_argument(option + " " + text + ": N = " + field + " periods is not in 1.." +
                                    std::to_string(kMaxStallPeriods));
    return static_cast<unsigned>(n);
}

}  // namespace

ModuleKill parse_module_kill(const std::string& text, int modules, const std::string& option) {
    static const std::regex re("^([0-9]{1,2})@([0-9]+(\\.[0-9]*)?)$");
    std::smatch m;
    if (!std::regex_match(text, m, re))
        throw std::invalid_argument(option + " " + text + ": expected K@T (module K in 1.." +
                                    std::to_string(modules) + ", T seconds after the arm is enabled, e.g. 2@0.5)");
    ModuleKill k{std::stoi(m[1].str()), seconds(m[2].str(), "time", option, text)};
    check_module(k.module, modules, option, text);
    return k;
}

ModuleSwap parse_module_swap(const std::string& text, int modules, const std::string& option) {
    static const std::regex re("^([0-9]{1,2})@([0-9]+(\\.[0-9]*)?)(:([0-9]+(\\.[0-9]*)?))?$");
    std::smatch m;
    if (!std::regex_match(text, m, re))
        throw std::invalid_argument(option + " " + text + ": expected K@T[:DELAY] (module K in 1.." +
                                    std::to_string(modules) +
                                    ", T seconds after the arm is enabled, the spare DELAY >= 0 s later, default 1; "
                                    "e.g. 3@5:1)");
    ModuleSwap s{std::stoi(m[1].str()), seconds(m[2].str(), "time", option, text), kDefaultSwapDelayS};
    if (m[4].matched) s.delay_s = seconds(m[5].str(), "delay", option, text);
    check_module(s.module, modules, option, text);
    return s;
}

Stall parse_module_stall(const std::string& text, int modules, const std::string& option) {
    static const std::regex re("^([0-9]{1,2})@([0-9]+(\\.[0-9]*)?):([0-9]+)$");
    std::smatch m;
    if (!std::regex_match(text, m, re))
        throw std::invalid_argument(option + " " + text + ": expected K@T:N (module K in 1.." + std::to_string(modules) +
                                    ", T seconds after the arm is enabled, N periods of --rate in 1.." +
                                    std::to_string(kMaxStallPeriods) + "; e.g. 2@1:5)");
    Stall s{std::stoi(m[1].str()), seconds(m[2].str(), "time", option, text), stall_periods(m[4].str(), option, text)};
    check_module(s.module, modules, option, text);
    return s;
}

Stall parse_master_stall(const std::string& text, const std::string& option) {
    static const std::regex re("^([0-9]+(\\.[0-9]*)?):([0-9]+)$");
    std::smatch m;
    if (!std::regex_match(text, m, re))
        throw std::invalid_argument(option + " " + text + ": expected T:N (T seconds after the arm is enabled, N " +
                                    "periods of --rate in 1.." + std::to_string(kMaxStallPeriods) + "; e.g. 1:5)");
    return Stall{0, seconds(m[1].str(), "time", option, text), stall_periods(m[3].str(), option, text)};
}

}  // namespace vdc::hil
