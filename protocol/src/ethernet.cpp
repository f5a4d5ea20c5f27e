#include "vdcbus/protocol/ethernet.hpp"

#include <cstring>

#include "vdcbus/protocol/byte_io.hpp"

namespace vdc::proto {

Encoded write_eth_header(std::span<std::uint8_t> out, const EthHeader& h) {
    detail::Writer w{out};
    w.bytes(h.dst);
    w.bytes(h.src);
    w.u16(h.ethertype);
    if (w.overflow) return {0, 0, Error::buffer_too_small};
    return {w.pos, 0, Error::ok};
}

Decoded<EthHeader> parse_eth_header(std::span<const std::uint8_t> frame, std::uint16_t expected_ethertype) {
    Decoded<EthHeader> r;
    if (frame.size() < kEthHeaderBytes) { r.error = Error::short_buffer; return r; }
    detail::Reader rd{frame};
    std::memcpy(r.value.dst.data(), rd.bytes(6).data(), 6);
    std::memcpy(r.value.src.data(), rd.bytes(6).data(), 6);
    r.value.ethertype = rd.u16();
    if (r.value.ethertype != expected_ethertype) r.error = Error::bad_ethertype;
    return r;
}

Encoded finish_eth_frame(std::span<std::uint8_t> frame, const EthHeader& h, std::size_t message_bytes) {
    const std::size_t total = eth_frame_length(message_bytes);
    if (frame.size() < total || message_bytes > kEthMaxPayload) return {0, 0, Error::buffer_too_small};
    const Encoded e = write_eth_header(frame, h);
    if (!e.ok()) return e;
    const std::size_t end = kEthHeaderBytes + message_bytes;
    if (total > end) std::memset(frame.data() + end, 0, total - end);
    return {total, 0, Error::ok};
}

}  // namespace vdc::proto
