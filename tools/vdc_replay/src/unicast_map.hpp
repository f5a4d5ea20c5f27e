// Where vdc-replay sends a frame the recorded master sent to one module (CONFIGURE,
// DESCRIPTOR_READ_REQUEST): the module under test is not the recorded one, so its MAC differs.
// learn (the default): the recorded module is known by the serial its DISCOVERY_REPLY in the
// capture gave; the live module that answers the replayed DISCOVERY_REQUEST with the same
// serial takes its frames. recorded: the capture's destination as it is (the same module,
// e.g. restarted on the same interface). fixed: one MAC for every unicast frame.
// Group and broadcast destinations are always kept. Pure: replies in, destinations out.
#pragma once
#include <map>
#include <optional>
#include <string>

#include "vdcbus/protocol/ethernet.hpp"

namespace vdc::replay {

class UnicastMap {
public:
    enum class Mode { learn, recorded, fixed };
    UnicastMap() = default;
    explicit UnicastMap(Mode m, proto::MacAddress fixed = {}) : mode_(m), fixed_(fixed) {}

    // A DISCOVERY_REPLY of the capture: `recorded` is its source.
    void recorded_reply(const proto::MacAddress& recorded, const std::string& serial);
    // A DISCOVERY_REPLY on the bus now: `live` is its source.
    void live_reply(const proto::MacAddress& live, const std::string& serial);

    // The destination for a frame the capture sent to `dst`; nullopt while learn mode has no
    // live module for it yet.
    std::optional<proto::MacAddress> destination(const proto::MacAddress& dst) const;
    // learn: the serial the capture gave `dst` (empty: its DISCOVERY_REPLY is not in the capture).
    std::string recorded_serial(const proto::MacAddress& dst) const;
    // learn: recorded MAC -> live MAC, for every recorded module that has a live one.
    std::map<proto::MacAddress, proto::MacAddress> learned() const;
    Mode mode() const { return mode_; }

private:
    Mode mode_ = Mode::learn;
    proto::MacAddress fixed_{};
    std::map<proto::MacAddress, std::string> recorded_;  // recorded MAC -> serial
    std::map<std::string, proto::MacAddress> live_;      // serial -> live MAC
};

}  // namespace vdc::replay
