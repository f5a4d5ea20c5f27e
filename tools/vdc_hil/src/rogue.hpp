// vdc-hil --rogue "ARGS": a station without the bus key on the run's bridge. Its own namespace
// vdc<pid>-r with "vdcbus0" on a bridge port (the bridge learns no MACs there unless
// --rogue-learning: a spoofed source would move the master's or a module's entry to the rogue's
// port until that station sends again, and divert its unicast frames, an availability attack
// out of the tags' reach that would blur what the test is about), and
// `vdc-rogue ARGS --interface vdcbus0 --json rogue.json --module-mac K=MAC...` in it, started after
// the master (docs/hil.md, "A rogue station").
#pragma once
#include <sys/types.h>

#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "process.hpp"
#include "topology.hpp"

namespace vdc::hil {

// "a b  c" → {"a", "b", "c"} (blanks separate; no quoting).
std::vector<std::string> split_blanks(const std::string& s);

class RogueStation {
public:
    // Builds the namespace and its bridge port; throws std::runtime_error.
    RogueStation(Topology& topo, pid_t owner, bool learning);

    // Starts vdc-rogue in the namespace with `args`, the interface, its --json in `work_dir` and
    // the MAC of every module (read from their namespaces) for forged replies.
    void start(const std::string& rogue_bin, const std::vector<std::string>& args, const std::string& work_dir,
               const std::vector<std::string>& module_namespaces);
    // SIGTERM (it writes its report and exits), SIGKILL after `grace`.
    void stop(std::chrono::milliseconds grace);

    const std::unique_ptr<Child>& child() const noexcept { return child_; }
    // Its --json, its exit, its namespace and learning: the summary's "rogue".
    nlohmann::json report();

private:
    std::string ns_;
    bool learning_;
    std::string json_path_;
    std::unique_ptr<Child> child_;
};

// The MAC of "vdcbus0" in namespace `ns` (`ip -n NS -o link show vdcbus0`).
std::string bus_mac_in(const std::string& ns);

}  // namespace vdc::hil
