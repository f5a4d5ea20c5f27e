// vdc-replay --candump LOG: a candump log's frames (can-utils `candump -l` / `-L`, read with
// vdc-dump's parser) back onto a SocketCAN interface, chosen per message (can_selection.hpp)
// and paced as an Ethernet replay (pacing.hpp). Each frame goes out as recorded: identifier,
// CAN FD or classic, bit-rate switch, data (FD padding included). CAN has no source address to
// rewrite and a module's node id is its address, so unicast destinations need no learning.
#pragma once
#include <csignal>
#include <cstdint>
#include <set>
#include <string>

#include "pacing.hpp"
#include "vdcbus/protocol/message.hpp"

namespace vdc::replay {

struct CanReplayOptions {
    std::string log;        // the candump log
    std::string interface;  // SocketCAN interface (can0, vcan0)
    std::set<proto::MsgType> types;  // empty: every type
    Pacing pacing;
    long long count = -1;   // stop after this many frames sent (-1: all)
    int priority = 0;       // SCHED_FIFO while replaying (0: SCHED_OTHER)
    bool json = false;
    std::string json_out;   // FILE or "-"
};

// Replays; exit status as vdc-replay's: 0 every selected frame sent, 1 some could not be sent,
// 2 bad input (the log, the interface). `stop` set (by a signal) ends the replay early.
int replay_candump(const CanReplayOptions& o, const volatile std::sig_atomic_t& stop);

}  // namespace vdc::replay
