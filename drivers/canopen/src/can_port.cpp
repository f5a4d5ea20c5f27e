#include "vdcbus/canopen/can_port.hpp"

#include <linux/can.h>

#include <cstdio>
#include <cstring>

#include "vdcbus/canopen/cob_id.hpp"
#include "vdcbus/rt/clock.hpp"

namespace vdc::canopen {

namespace {
bool to_frame(const drv::Received& r, std::span<const std::uint8_t> buf, Frame& f) noexcept {
    const std::uint32_t id = r.source.can_id;
    if ((id & CAN_EFF_FLAG) || r.wire_length > kFrameData) return false;
    f.id = id & CAN_SFF_MASK;
    f.len = static_cast<std::uint8_t>(r.length);
    f.data = {};
    std::memcpy(f.data.data(), buf.data(), r.length);
    return true;
}

std::string object_name(std::uint16_t index, std::uint8_t sub) {
    char s[16];
    std::snprintf(s, sizeof s, "0x%04X:%02X", index, sub);
    return s;
}
}  // namespace

drv::Status send_frame(drv::Transport& t, const Frame& f) noexcept {
    return t.send(drv::Address{{}, f.id}, f.payload());
}

drv::Status receive_frame(drv::Transport& t, drv::MonoNs deadline, Frame& f, drv::MonoNs* stamp) noexcept {
    std::array<std::uint8_t, 64> buf{};
    for (;;) {
        drv::Received r;
        const drv::Status s = t.receive(buf, deadline, r);
        if (s != drv::Status::ok && s != drv::Status::truncated) return s;
        if (!to_frame(r, buf, f)) continue;  // not CANopen on classic CAN
        if (stamp) *stamp = r.kernel_monotonic_ns ? r.kernel_monotonic_ns : rt::now_ns();
        return drv::Status::ok;
    }
}

drv::Status try_receive_frame(drv::Transport& t, Frame& f, drv::MonoNs* stamp) noexcept {
    std::array<std::uint8_t, 64> buf{};
    for (;;) {
        drv::Received r;
        const drv::Status s = t.try_receive(buf, r);
        if (s != drv::Status::ok && s != drv::Status::truncated) return s;
        if (!to_frame(r, buf, f)) continue;
        if (stamp) *stamp = r.kernel_monotonic_ns ? r.kernel_monotonic_ns : rt::now_ns();
        return drv::Status::ok;
    }
}

std::vector<drv::CanFilter> host_filters(std::uint8_t node) {
    return {{cob::emcy(node), CAN_SFF_MASK},      {cob::tpdo(1, node), CAN_SFF_MASK},
            {cob::tpdo(2, node), CAN_SFF_MASK},   {cob::tpdo(3, node), CAN_SFF_MASK},
            {cob::tpdo(4, node), CAN_SFF_MASK},   {cob::sdo_tx(node), CAN_SFF_MASK},
            {cob::heartbeat(node), CAN_SFF_MASK}};
}

std::vector<drv::CanFilter> device_filters(std::uint8_t node) {
    return {{cob::nmt, CAN_SFF_MASK},           {cob::sync, CAN_SFF_MASK},
            {cob::rpdo(1, node), CAN_SFF_MASK}, {cob::rpdo(2, node), CAN_SFF_MASK},
            {cob::rpdo(3, node), CAN_SFF_MASK}, {cob::rpdo(4, node), CAN_SFF_MASK},
            {cob::sdo_rx(node), CAN_SFF_MASK}};
}

drv::CanConfig classic_can_config(const std::string& interface, std::vector<drv::CanFilter> filters) {
    drv::CanConfig c;
    c.interface = interface;
    c.fd = false;
    c.filters = std::move(filters);
    return c;
}

BlockingSdo::BlockingSdo(drv::Transport& t, std::uint8_t node, std::int64_t timeout_ns)
    : t_(t), client_(node, timeout_ns) {}

AbortCode BlockingSdo::run(Frame request) {
    if (send_frame(t_, request) != drv::Status::ok) {
        client_.abort(abort_code::general);
        return abort_code::general;
    }
    while (client_.state() == SdoState::busy) {
        Frame f;
        drv::MonoNs stamp = 0;
        const std::int64_t deadline = rt::now_ns() + client_.timeout_ns();
        const drv::Status s = receive_frame(t_, deadline, f, &stamp);
        const std::int64_t now = rt::now_ns();
        if (s == drv::Status::ok) {
            if (f.id != cob::sdo_tx(client_.node())) {
                if (on_other) on_other(f, stamp);
                continue;
            }
            if (const auto next = client_.on_response(f, now)) send_frame(t_, *next);
        } else if (s != drv::Status::timed_out) {
            client_.abort(abort_code::general);
            return abort_code::general;
        }
        if (const auto a = client_.poll(now)) send_frame(t_, *a);
    }
    return client_.state() == SdoState::done ? abort_code::none : client_.abort_code();
}

AbortCode BlockingSdo::upload(std::uint16_t index, std::uint8_t sub, std::vector<std::uint8_t>& out) {
    const AbortCode c = run(client_.start_upload(index, sub, rt::now_ns()));
    if (c == abort_code::none) out.assign(client_.data().begin(), client_.data().end());
    return c;
}

AbortCode BlockingSdo::download(std::uint16_t index, std::uint8_t sub, std::span<const std::uint8_t> data) {
    return run(client_.start_download(index, sub, data, rt::now_ns()));
}

std::uint32_t BlockingSdo::read_u32(std::uint16_t index, std::uint8_t sub) {
    std::vector<std::uint8_t> d;
    if (const AbortCode c = upload(index, sub, d); c != abort_code::none)
        throw SdoError(c, "node " + std::to_string(client_.node()) + ": SDO read " + object_name(index, sub) +
                              " aborted: " + describe_abort(c));
    return get_le(d);
}

std::string BlockingSdo::read_string(std::uint16_t index, std::uint8_t sub) {
    std::vector<std::uint8_t> d;
    if (const AbortCode c = upload(index, sub, d); c != abort_code::none)
        throw SdoError(c, "node " + std::to_string(client_.node()) + ": SDO read " + object_name(index, sub) +
                              " aborted: " + describe_abort(c));
    return {d.begin(), d.end()};
}

void BlockingSdo::write(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::size_t size) {
    std::uint8_t b[4];
    put_u32(b, value);
    if (const AbortCode c = download(index, sub, {b, size}); c != abort_code::none) {
        char v[24];
        std::snprintf(v, sizeof v, "0x%0*X", static_cast<int>(2 * size), value);
        throw SdoError(c, "node " + std::to_string(client_.node()) + ": SDO write " + object_name(index, sub) +
                              " = " + v + " aborted: " + describe_abort(c));
    }
}

}  // namespace vdc::canopen
