// What the master knows of one module, and that module's small state machine, stepped by
// MasterNode every time something happens to it (as an EtherCAT master steps each slave's):
//
//   absent → discovered → described → configured → enabled ⇄ held → lost
//                                      ↑              └──────────→ faulted
//                                      └── (recovery: a spare fits) ──┘
//
// discovered: it answered DISCOVERY; described: its descriptor was read and parsed;
// configured: it accepted CONFIGURE (address, session, rate); enabled: it accepted ENABLE
// and answers every cycle; held: it missed its last reply (its last value is held, at most
// hold_cycles in a row); lost: it missed more than that; faulted: it reported a fault.
// A lost or faulted position is vacant: while the arm is held, a module that answers
// rediscovery for it (a spare, or the same module back) is read, checked and configured
// (Recovery stages below), and the position is configured again.
#pragma once
#include <cstdint>
#include <limits>
#include <string>

#include "vdcbus/core/module_descriptor.hpp"
#include "vdcbus/drivers/transport.hpp"
#include "vdcbus/master/recovery_event.hpp"
#include "vdcbus/protocol/management.hpp"

namespace vdc::master {

enum class SlotState : std::uint8_t { absent, discovered, described, configured, enabled, held, lost, faulted };
const char* to_string(SlotState s);

struct ModuleInfo {
    std::string name;
    std::string serial;
    // Who it is on the bus: its MAC on Ethernet, its node id on CAN (drivers/transport.hpp).
    drv::Address station{};
    std::uint8_t address = 0;  // chain position 1..n once assembled
    // The address it answered discovery with, which management before CONFIGURE is addressed
    // to: 0 for an unconfigured module on Ethernet; on CAN always its node id (docs/protocol.md §6.2).
    std::uint8_t bus_address = 0;
    std::string descriptor_text;
    ModuleDescriptor descriptor;
    // What it said it was in its DISCOVERY_REPLY: a module left in fault by a master that died
    // is RESET before CONFIGURE (the takeover, docs/master.md "Start-up").
    proto::ModuleState state_at_discovery = proto::ModuleState::unconfigured;
};

// "m2 (02:76:64:63:00:02)": how messages name a module.
std::string label(const ModuleInfo& m);
// The same without allocating (the real-time thread's messages): the station as
// drv::to_string writes it, and the fault bits' names as proto::fault_text does.
FixedText<24> station_text(const drv::Address& a) noexcept;
FixedText<256> fault_names(std::uint32_t bits) noexcept;
// Why a descriptor read cannot go on: a total length above kMaxDescriptorBytes, or one that
// changed between chunks (`known`: an earlier chunk said `before`).
std::string descriptor_size_problem(bool known, std::uint32_t before, std::uint32_t now);

// One management transaction in flight to one module (descriptor chunk, CONFIGURE, a state
// command): when its answer is due and how many times it was sent.
struct Transaction {
    std::int64_t deadline_ns = std::numeric_limits<std::int64_t>::max();
    int tries = 0;
    bool open() const { return deadline_ns != std::numeric_limits<std::int64_t>::max(); }
    void close() { deadline_ns = std::numeric_limits<std::int64_t>::max(); }
};

// Where a vacant position's recovery stands (docs/master.md, "Recovery").
enum class Recovery : std::uint8_t {
    none,         // nothing offered yet (or the last offer was refused)
    reading,      // a candidate answered DISCOVERY: its descriptor is being read
    resetting,    // it fits but is in fault: RESET first
    configuring,  // CONFIGURE into the running session
};

struct ModuleSlot {
    ModuleInfo info;
    SlotState state = SlotState::absent;
    Transaction pending;
    std::uint32_t descriptor_total = 0;  // total_length of the descriptor, once a reply said it
    bool have_total = false;
    int command_result = -1;  // last state command: -1 no answer, 0 rejected, 1 accepted
    bool resetting = false;   // configuring: a RESET is in flight before CONFIGURE
    // Recovery of a vacant position: the candidate (same address) and its stage.
    ModuleInfo spare;
    Recovery recovery = Recovery::none;
    bool spare_dynamics = false;  // the candidate fits, with dynamics of its own (baselines rebuilt)
    bool vacant() const { return state == SlotState::lost || state == SlotState::faulted; }
};

// The cyclic step of one module's machine, after an exchange closed: `consecutive` replies in
// a row missing. Returns the new state (enabled, held or lost; a fault is sticky).
constexpr SlotState step_cyclic(SlotState s, std::uint32_t consecutive, std::uint32_t hold_cycles) {
    if (s == SlotState::faulted || s == SlotState::lost) return s;
    if (consecutive == 0) return SlotState::enabled;
    return consecutive > hold_cycles ? SlotState::lost : SlotState::held;
}

}  // namespace vdc::master
