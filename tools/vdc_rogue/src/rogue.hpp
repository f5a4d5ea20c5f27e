// One run of the rogue station: listen until the master cycles, record the master's D frames
// for --start-after seconds, then attack for --duration seconds, each attack at --rate shots a
// second, timed off the master's own frames (a forged D right after the master's B, so it can
// reach the modules before the master's D; a forged A reply right after the A request). The
// floods run on a thread of their own in the same window, --flood-rate frames a second each,
// paced in batches of --flood-batch on CLOCK_MONOTONIC.
#pragma once
#include <atomic>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "attacks.hpp"
#include "vdcbus/protocol/config.hpp"
#include "vdcbus/protocol/ethernet.hpp"

namespace vdc::rogue {

struct RogueOptions {
    std::string interface;
    proto::ProtocolConfig protocol;  // EtherType, group MAC, scales (the defaults unless told)
    std::vector<Attack> attacks;
    double start_after_s = 0.5;  // from the first A request seen: the recording window of replay_d
    double duration_s = 2.0;     // of attacks
    double rate_hz = 20.0;       // shots per second of each attack
    double flood_rate_fps = 100000.0;  // frames per second of each flood
    int flood_batch = 64;              // frames per sendmmsg of a flood
    double torque_nm = 90.0;     // the forged D's torque (every module's package)
    double position_rad = 1.0;   // the forged A reply's joint position
    int target_module = 2;       // the address whose A reply is forged
    std::map<int, proto::MacAddress> module_macs;  // --module-mac
    std::string record_file;     // pcap of every frame seen
    std::string replay_file;     // pcap of an earlier run: previous_session
    bool replay_as_master = true;  // previous_session frames get the current master's MAC as source
    double wait_s = 30.0;        // give up when no master cycles within this
    std::uint64_t seed = 0;
    int priority = 0, cpu = -1;
};

// Runs until the attack window is over, `stop` is set or the wait for a master times out.
// Returns the report (--json); `exit_code` in it is 0 when the attacks ran, 1 when no master
// was seen. Throws SocketError / std::runtime_error for the interface and the files.
nlohmann::ordered_json run_rogue(const RogueOptions& o, const std::atomic<int>& stop);

}  // namespace vdc::rogue
