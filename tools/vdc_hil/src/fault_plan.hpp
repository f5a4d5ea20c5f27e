// Fault injection of vdc-hil: kill a module (SIGKILL its own daemon, or close its node inside
// the shared module host), swap a module for a spare, SIGKILL the master (and start a new one)
// at a given time of the run. Times count from the moment the arm is first enabled (a module's
// enable seen in the virtual arm's shared memory), wall clock, so start-up time does not shift
// them.
#pragma once
#include <optional>
#include <string>
#include <vector>

namespace vdc::hil {

struct ModuleKill {
    int module = 0;    // 1-based
    double at_s = 0.0;
};

// "K@T", e.g. "2@0.5": module 2 at 0.5 s. Throws std::invalid_argument naming `option` and the
// allowed form.
ModuleKill parse_module_kill(const std::string& text, int modules, const std::string& option = "--kill-module");

// A hot swap: module K dies at `at_s` and a spare takes its chain position `delay_s` later.
struct ModuleSwap {
    int module = 0;  // 1-based
    double at_s = 0.0;
    double delay_s = 1.0;
};

inline constexpr double kDefaultSwapDelayS = 1.0;

// "K@T[:DELAY]", e.g. "3@5:1" (module 3 at 5 s, the spare 1 s later) or "3@5" (DELAY = 1 s).
// Throws std::invalid_argument naming `option`, the allowed form and the module range.
ModuleSwap parse_module_swap(const std::string& text, int modules, const std::string& option = "--swap-module");

// A stall: the process is SIGSTOPped for `periods` periods of the run's rate, then SIGCONTed.
// module 0 = the master; K = module K's daemon (with --daemons shared, the one host process,
// so every module stalls at once).
struct Stall {
    int module = 0;
    double at_s = 0.0;
    unsigned periods = 1;
};

inline constexpr unsigned kMaxStallPeriods = 100000;

// "K@T:N" (module K's daemon, N periods) for --stall-module, "T:N" for --stall-master. Throws
// std::invalid_argument naming `option`, the allowed form and ranges.
Stall parse_module_stall(const std::string& text, int modules, const std::string& option = "--stall-module");
Stall parse_master_stall(const std::string& text, const std::string& option = "--stall-master");

}  // namespace vdc::hil
