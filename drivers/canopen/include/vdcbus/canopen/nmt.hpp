// Network management (CiA 301, 7.2.8): the master's NMT commands (COB-ID 0x000, two bytes:
// command, node id or 0 for all), a node's states as it reports them in its boot-up and
// heartbeat messages (COB-ID 0x700 + node, one byte), and the NMT slave state machine of a
// device with its heartbeat producer (object 0x1017).
#pragma once
#include <cstdint>
#include <optional>

#include "vdcbus/canopen/frame.hpp"

namespace vdc::canopen {

enum class NmtCommand : std::uint8_t {
    start = 0x01,                  // start remote node: operational
    stop = 0x02,                   // stop remote node: stopped
    enter_pre_operational = 0x80,
    reset_node = 0x81,             // application and communication reset, then boot-up
    reset_communication = 0x82,    // communication objects (0x1000-0x1FFF) reset, then boot-up
};
const char* to_string(NmtCommand c) noexcept;

// The state byte of a heartbeat (0x00 = the boot-up message).
enum class NmtState : std::uint8_t {
    boot_up = 0x00,  // initialisation; sent once as the boot-up message
    stopped = 0x04,
    operational = 0x05,
    pre_operational = 0x7F,
};
const char* to_string(NmtState s) noexcept;

Frame nmt_frame(NmtCommand command, std::uint8_t node);  // node 0: every node
struct NmtRequest {
    NmtCommand command;
    std::uint8_t node;  // 0: every node
};
// A valid NMT command frame (COB-ID 0, two bytes, a known command), else nullopt.
std::optional<NmtRequest> parse_nmt(const Frame& f) noexcept;

Frame heartbeat_frame(std::uint8_t node, NmtState state);
// The state of a boot-up or heartbeat frame of any node (bit 7, the node-guarding toggle, is
// ignored); nullopt for a frame that is neither.
std::optional<NmtState> parse_heartbeat(const Frame& f) noexcept;

// The device side: state, the reaction to commands and the heartbeat producer.
class NmtSlave {
public:
    enum class Reset : std::uint8_t { none, node, communication };

    explicit NmtSlave(std::uint8_t node) : node_(node) {}

    // End of initialisation: enter pre-operational, return the boot-up message. Call at power-on
    // and after the application has done the reset an on_command() asked for.
    Frame boot(std::int64_t now_ns);
    // An NMT frame: applies it if it addresses this node (or all) and returns the reset the
    // application must now do (then call boot()).
    Reset on_command(const Frame& f);
    // The heartbeat to send now, if the producer time (ms, 0 = off) has passed since the last.
    std::optional<Frame> poll(std::int64_t now_ns, std::uint16_t producer_ms);
    // When poll() sends the next heartbeat (INT64_MAX: none are produced).
    std::int64_t next_heartbeat_ns(std::uint16_t producer_ms) const noexcept;

    NmtState state() const noexcept { return state_; }
    // PDOs are exchanged only when operational; SDO in pre-operational and operational.
    bool pdo_allowed() const noexcept { return state_ == NmtState::operational; }
    bool sdo_allowed() const noexcept { return state_ == NmtState::operational || state_ == NmtState::pre_operational; }
    std::uint8_t node() const noexcept { return node_; }
    void set_node(std::uint8_t node) noexcept { node_ = node; }

private:
    std::uint8_t node_;
    NmtState state_ = NmtState::boot_up;
    std::int64_t last_heartbeat_ns_ = 0;
};

}  // namespace vdc::canopen
