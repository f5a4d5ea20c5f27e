// The frames a station without the bus key can make (pure: no I/O, no clock). Every vdc
// message is built with the protocol codec (vdc::proto), so a receiver refuses it for the
// reason the attack is about (its tag, its cycle, its session, its CRC), never because the
// rogue got the format wrong. Each function writes a whole Ethernet frame into `out` and returns
// its length (0 when the codec refused: a bug of the caller's parameters).
#pragma once
#include <cstddef>
#include <cstdint>
#include <random>
#include <span>

#include "vdcbus/protocol/auth.hpp"
#include "vdcbus/protocol/config.hpp"
#include "vdcbus/protocol/ethernet.hpp"

namespace vdc::rogue {

using Frame = std::span<std::uint8_t>;

// What the header of a forged message carries: read off the wire (bus_view.hpp).
struct Stamp {
    std::uint32_t cycle = 0;
    std::uint16_t session = 0;
    proto::Profile profile = proto::Profile::compact16;
};

// How a forged message is (not) authenticated: no tag, or a tag made with a key that is not the
// bus's (same key id as the bus's frames, so the receiver computes the tag and finds it wrong).
enum class Tagging : std::uint8_t { none, wrong_key };

// `length` random bytes after an Ethernet header with the protocol's EtherType (46 ≤ length ≤ 1500).
std::size_t garbage_frame(Frame out, const proto::MacAddress& dst, const proto::MacAddress& src,
                          std::uint16_t ethertype, std::size_t length, std::mt19937_64& rng);

// An A request of the master at `src` for modules 1..count (untagged).
std::size_t a_request_frame(Frame out, const proto::ProtocolConfig& cfg, const proto::MacAddress& src,
                            const Stamp& stamp, std::uint8_t count);

// A B for modules 1..count with zero velocities (untagged), as from the master at `src`.
std::size_t b_frame(Frame out, const proto::ProtocolConfig& cfg, const proto::MacAddress& src, const Stamp& stamp,
                    std::uint8_t count);

// A D for modules first..first+count-1, every package carrying `torque` (VDC's projection
// torque D_k, or in torque mode the joint torque: the same bytes), as the master at `src` would
// send it for `stamp` — then tagged per `tagging` with `wrong_key` over `src`.
std::size_t d_frame(Frame out, const proto::ProtocolConfig& cfg, const proto::MacAddress& src, const Stamp& stamp,
                    std::uint8_t first, std::uint8_t count, double torque, Tagging tagging,
                    const proto::AuthKey& wrong_key);

// An A reply of module `address` from `module_mac` to `master_mac` with joint position `q`
// (and, in full32, velocity 0), tagged per `tagging`.
std::size_t a_reply_frame(Frame out, const proto::ProtocolConfig& cfg, const proto::MacAddress& master_mac,
                          const proto::MacAddress& module_mac, const Stamp& stamp, std::uint8_t address, double q,
                          Tagging tagging, const proto::AuthKey& wrong_key);

// A frame whose vdc message has a valid header and payload and a CRC that does not match
// (the D of d_frame, untagged, with one CRC bit flipped).
std::size_t bad_crc_frame(Frame out, const proto::ProtocolConfig& cfg, const proto::MacAddress& dst,
                          const proto::MacAddress& src, const Stamp& stamp, std::uint8_t count);

// A recorded frame sent again: copied, with its source MAC replaced by `src` when given (a
// frame of an earlier run sent as the current master's). The vdc message is untouched, so a
// tag it carries is still over its original sender.
std::size_t replayed_frame(Frame out, std::span<const std::uint8_t> recorded, const proto::MacAddress* src);

// A key with `id` and random bytes: not the bus's (2^-256 that it is).
proto::AuthKey random_key(std::uint8_t id, std::mt19937_64& rng);

}  // namespace vdc::rogue
