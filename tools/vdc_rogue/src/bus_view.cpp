#include "bus_view.hpp"

#include "vdcbus/protocol/auth.hpp"
#include "vdcbus/protocol/cyclic.hpp"

namespace vdc::rogue {

Observation BusView::observe(std::span<const std::uint8_t> frame) {
    Observation o;
    const auto eth = proto::parse_eth_header(frame, cfg_.ethertype);
    if (!eth.ok()) return o;
    const auto m = proto::decode_message(proto::eth_payload(frame));
    if (!m.ok()) return o;
    const proto::Header& h = m.value.header;
    o.vdc = true;
    o.type = h.type;
    o.cycle = h.cycle;
    const bool group = eth.value.dst == cfg_.group_mac;
    const auto t = h.type;
    if (group && (t == proto::MsgType::a_request || t == proto::MsgType::b || t == proto::MsgType::d)) {
        o.from_master = true;
        master_ = eth.value.src;
        tagged_ = (h.flags & proto::kFlagAuthTag) != 0;
        key_id_ = proto::key_id_of(h);
        if (t == proto::MsgType::a_request) {
            const auto a = proto::decode_a_request(m.value, proto::ProtocolConfig{h.profile, cfg_.scales,
                                                                                  cfg_.ethertype, cfg_.group_mac});
            if (a.ok()) {
                session_ = h.session;
                cycle_ = h.cycle;
                profile_ = h.profile;
                module_count_ = static_cast<std::uint8_t>(a.value.first + a.value.count - 1);
                ++a_requests_;
            }
        }
    } else if ((t == proto::MsgType::a_reply || t == proto::MsgType::c_reply) && h.address != proto::kUnconfigured &&
               h.address != proto::kBroadcast) {
        modules_[h.address] = eth.value.src;
    }
    return o;
}

}  // namespace vdc::rogue
