// What a station on the bus learns by listening, without any key (pure). The master's group
// frames (A_REQUEST, B, D go to the group MAC, so every bridge port sees them) give away its MAC,
// the session id, the cycle counter, the profile, the number of modules and the id of the bus
// key; a module's reply, where one is seen (a flooded frame, or one diverted to this port),
// gives its MAC and address. Headers only: the CRC is checked, tags are not (there is no key).
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <span>

#include "vdcbus/protocol/config.hpp"
#include "vdcbus/protocol/ethernet.hpp"
#include "vdcbus/protocol/message.hpp"

namespace vdc::rogue {

struct Observation {
    bool vdc = false;  // a vdc message with a valid CRC
    proto::MsgType type = proto::MsgType::a_request;
    bool from_master = false;  // a master → all frame (A_REQUEST, B, D) on the group MAC
    std::uint32_t cycle = 0;
};

class BusView {
public:
    explicit BusView(const proto::ProtocolConfig& cfg) : cfg_(cfg) {}

    // One received Ethernet frame (header included).
    Observation observe(std::span<const std::uint8_t> frame);

    // Set from an option: the station of module `address` (1-254).
    void set_module_mac(std::uint8_t address, const proto::MacAddress& mac) { modules_[address] = mac; }

    bool cycling() const noexcept { return master_.has_value() && session_ != 0; }
    const std::optional<proto::MacAddress>& master_mac() const noexcept { return master_; }
    std::uint16_t session() const noexcept { return session_; }
    std::uint32_t cycle() const noexcept { return cycle_; }  // of the last A_REQUEST
    proto::Profile profile() const noexcept { return profile_; }
    std::uint8_t module_count() const noexcept { return module_count_; }
    bool tagged() const noexcept { return tagged_; }  // the master's frames carry a tag
    std::uint8_t key_id() const noexcept { return key_id_; }
    const std::optional<proto::MacAddress>& module_mac(std::uint8_t address) const { return modules_[address]; }
    std::uint64_t a_requests_seen() const noexcept { return a_requests_; }

private:
    proto::ProtocolConfig cfg_;
    std::optional<proto::MacAddress> master_;
    std::uint16_t session_ = 0;
    std::uint32_t cycle_ = 0;
    proto::Profile profile_ = proto::Profile::compact16;
    std::uint8_t module_count_ = 0;
    bool tagged_ = false;
    std::uint8_t key_id_ = 0;
    std::uint64_t a_requests_ = 0;
    std::array<std::optional<proto::MacAddress>, 256> modules_{};
};

}  // namespace vdc::rogue
