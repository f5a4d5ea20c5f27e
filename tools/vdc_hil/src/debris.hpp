// What vdc-hil runs leave behind, found by the naming scheme (naming.hpp): network namespaces,
// root-side links, marked bridges, shared-memory segments and processes. Used at start-up to
// remove a dead run's debris and after a run (and by the tests) to prove nothing is left.
#pragma once
#include <sys/types.h>

#include <optional>
#include <string>
#include <vector>

namespace vdc::hil {

struct Leftovers {
    std::vector<std::string> namespaces, links, bridges, shm;
    std::vector<pid_t> processes;  // processes whose command line names a run's shm segment
    bool empty() const noexcept {
        return namespaces.empty() && links.empty() && bridges.empty() && shm.empty() && processes.empty();
    }
    std::string describe() const;
};

// Everything of the scheme, of one run (owner) or of every run (nullopt). `self` is excluded
// from processes.
Leftovers scan_leftovers(std::optional<pid_t> owner);

// Removes the debris of runs whose vdc-hil is gone (processes first, then namespaces, links,
// bridges, shm). Returns one line per thing removed.
std::vector<std::string> remove_stale_debris();

// Fails (std::runtime_error) if a link named `bridge` exists that is not a stale vdc-hil
// bridge: a live run's, or one vdc-hil did not make. A stale one has been removed by then.
void check_bridge_free(const std::string& bridge);

}  // namespace vdc::hil
