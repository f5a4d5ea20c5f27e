#include "unicast_map.hpp"

namespace vdc::replay {

void UnicastMap::recorded_reply(const proto::MacAddress& recorded, const std::string& serial) {
    recorded_[recorded] = serial;
}

void UnicastMap::live_reply(const proto::MacAddress& live, const std::string& serial) { live_[serial] = live; }

std::optional<proto::MacAddress> UnicastMap::destination(const proto::MacAddress& dst) const {
    if ((dst[0] & 0x01) != 0) return dst;  // group bit: multicast or broadcast
    switch (mode_) {
        case Mode::recorded: return dst;
        case Mode::fixed: return fixed_;
        case Mode::learn: break;
    }
    const auto r = recorded_.find(dst);
    if (r == recorded_.end()) return std::nullopt;
    const auto l = live_.find(r->second);
    if (l == live_.end()) return std::nullopt;
    return l->second;
}

std::string UnicastMap::recorded_serial(const proto::MacAddress& dst) const {
    const auto r = recorded_.find(dst);
    return r == recorded_.end() ? std::string() : r->second;
}

std::map<proto::MacAddress, proto::MacAddress> UnicastMap::learned() const {
    std::map<proto::MacAddress, proto::MacAddress> out;
    for (const auto& [mac, serial] : recorded_)
        if (const auto l = live_.find(serial); l != live_.end()) out[mac] = l->second;
    return out;
}

}  // namespace vdc::replay
