// vdc-impair's forwarding loop: two AF_PACKET sockets (ETH_P_ALL, each bound to one interface,
// promiscuous, PACKET_IGNORE_OUTGOING so a socket never takes back what it sent), one Lane per
// direction, one thread waiting in ppoll until a frame arrives or the next queued one is due.
#pragma once
#include <atomic>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "spec.hpp"

namespace vdc::impair {

struct ForwarderOptions {
    std::string a, b;         // the two interfaces
    ImpairSpec a_to_b, b_to_a;
    std::uint64_t seed = 1;   // lane a->b draws from seed, b->a from a second stream of it
    std::size_t queue = 1024; // frames in flight per direction
    int priority = 0;         // SCHED_FIFO (0: SCHED_OTHER)
    int cpu = -1;
    double duration_s = 0.0;  // 0: until a signal
};

// Thrown when a socket cannot be set up (the message names the interface and the reason).
struct ForwarderError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// The two draw sequences of a seed (a->b, b->a).
std::uint64_t lane_seed(std::uint64_t seed, int direction);

// Runs until `stop` is non-zero, duration_s has passed or an interface fails; returns the
// report (counters per direction, how it ended, "exit_code" 0 or 1). Logs "forwarding A <-> B"
// once both sockets are bound: from then on every frame is taken.
nlohmann::ordered_json run_forwarder(const ForwarderOptions& o, const std::atomic<int>& stop);

}  // namespace vdc::impair
