// vdc-hil --impair TARGET:SPEC: a vdc-impair forwarder on a station's link. TARGET m (the
// master's link), kK (module K's) or all (every link); SPEC is vdc-impair's (tools/vdc_impair,
// spec.hpp). The station's root-side veth end leaves the bridge and a second veth pair takes
// its place there; vdc-impair forwards between the two (docs/hil.md, "Impairing the bus"):
//   vdcbus0 (in the namespace) = vdc<pid>hK --vdc-impair-- vdc<pid>iK = vdc<pid>jK (bridge port)
// (m instead of K for the master). The forwarder of link L (0 for m, K for kK) draws from
// seed 1000 * --seed + L, so a run is reproduced by its --seed.
#pragma once
#include <sys/types.h>

#include <chrono>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "process.hpp"
#include "spec.hpp"
#include "topology.hpp"

namespace vdc::hil {

// One link's impairment. module 0 is the master's link.
struct LinkImpairment {
    int module = 0;
    std::string given;  // the --impair argument it came from
    impair::ImpairSpec spec;
    std::string target() const { return module == 0 ? "m" : "k" + std::to_string(module); }
};

// The links of every --impair argument, for a bus of `modules` modules, master first then by
// module. Throws std::invalid_argument naming the argument: a bad TARGET (allowed m, k1..kN,
// all), a bad SPEC (vdc-impair's message), or a link given twice.
std::vector<LinkImpairment> plan_impairments(const std::vector<std::string>& args, int modules);

// The forwarders' seed for link `module` (0: the master's) from vdc-hil's --seed.
std::uint64_t impair_seed(std::uint64_t hil_seed, int module);

class Impairments {
public:
    struct Options {
        pid_t owner = 0;
        std::string impair_bin;  // vdc-impair
        std::string work_dir;    // impair-<target>.json/.out go here
        std::uint64_t seed = 1;  // vdc-hil's --seed
        int priority = 75;       // the forwarders' SCHED_FIFO priority
        int cpu = -1;            // and their CPU (-1: none)
    };
    Impairments(Options o, std::vector<LinkImpairment> links);
    Impairments(const Impairments&) = delete;
    Impairments& operator=(const Impairments&) = delete;

    // Moves each target's link off the bridge onto a forwarder (topology.insert_forwarder)
    // and starts its vdc-impair; returns once every one forwards. Throws std::runtime_error.
    void start(Topology& topology);
    // SIGTERM (each writes its report), then SIGKILL after `grace`. Idempotent.
    void stop(std::chrono::milliseconds grace);
    // The summary's "impairments": per link the target, SPEC, mechanism, links and counters
    // (from_station: frames the station sent, to_station: frames it was sent).
    nlohmann::json report() const;

private:
    struct Forwarder {
        LinkImpairment link;
        std::string station_link, forwarder_link, bridge_port, json_path;
        std::unique_ptr<Child> child;
    };
    Options o_;
    std::vector<Forwarder> fw_;
};

}  // namespace vdc::hil
