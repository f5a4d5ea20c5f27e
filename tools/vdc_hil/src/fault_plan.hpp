// Fault injection of vdc-hil: kill a module (SIGKILL its own daemon, or close its node inside
// the shared module host) or SIGKILL the master at a given time of the run.
// Times count from the moment the arm is first enabled (a module's enable seen in the
// virtual arm's shared memory), wall clock, so start-up time does not shift them.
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

}  // namespace vdc::hil
