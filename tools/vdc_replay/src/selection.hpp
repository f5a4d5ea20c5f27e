// Which captured frames vdc-replay puts on the bus. By default only the master's messages
// (A_REQUEST, B, D, DISCOVERY_REQUEST, DESCRIPTOR_READ_REQUEST, CONFIGURE, STATE_COMMAND):
// the modules' own replies are what the daemon under test answers, so replaying them would
// put a second, recorded module on the bus. --type and --source choose otherwise. Pure.
#pragma once
#include <cstdint>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "frame.hpp"

namespace vdc::replay {

// Why a frame is not sent (or `send`).
enum class Verdict : std::uint8_t {
    send,
    not_vdc,    // runt, or another EtherType
    corrupt,    // the vdc message does not decode (CRC, length, version, unknown type)
    cut,        // the record is shorter than the frame was on the wire (snaplen)
    type,       // its type is not selected
    source,     // its source MAC is not selected
    incomplete, // CAN: a segment of a message that never completed (can_selection.hpp)
};
const char* verdict_name(Verdict v);  // "not_vdc", "corrupt", ... (JSON keys)

struct Selection {
    std::set<proto::MsgType> types;           // empty: every type
    std::vector<proto::MacAddress> sources;   // empty: every source
    Verdict judge(const dump::DecodedFrame& f) const;
};

// The default: every type the master sends.
Selection master_frames();

// "02:00:00:00:00:01" (':' or '-' between the bytes, any case). Throws std::invalid_argument
// naming the text and the form.
proto::MacAddress parse_mac(std::string_view text);
std::string mac_text(const proto::MacAddress& m);

}  // namespace vdc::replay
