#include "display_filter.hpp"

#include <algorithm>

namespace vdc::dump {

bool DisplayFilter::keep(DecodedFrame& f) const {
    if (!active()) return true;
    const bool message = f.link == Link::can ? f.can.event == CanEvent::message : f.ethernet_ok && f.is_vdc;
    if (!message || !f.header_read || !f.type_known) return false;
    if (!types.empty() && !types.count(f.header.type)) return false;
    if (addresses.empty() || addresses.count(f.header.address)) return true;
    // A_REQUEST, B and D address modules first..first+count-1 (their header address is the
    // broadcast one): each of them is concerned.
    const proto::MsgType t = f.header.type;
    if (!f.cyclic || !f.crc_ok || !(t == proto::MsgType::a_request || t == proto::MsgType::b || t == proto::MsgType::d))
        return false;
    const unsigned last = unsigned(f.first) + f.count;  // one past
    if (std::none_of(addresses.begin(), addresses.end(), [&](unsigned a) { return a >= f.first && a < last; }))
        return false;
    std::erase_if(f.packages, [&](const Package& p) { return addresses.count(p.address) == 0; });
    return true;
}

}  // namespace vdc::dump
