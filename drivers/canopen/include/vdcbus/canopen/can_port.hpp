// The thin edge between the passive CANopen core and a bus: Frame over a drv::Transport
// (SocketCAN, classic CAN), the receive filters of a host and of a device, and a blocking SDO
// client for configuration time (before a module enables, never from a real-time cycle).
// Library vdc_canopen_port (links vdc_can); the core itself stays in vdc_canopen.
#pragma once
#include <cstdint>
#include <functional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "vdcbus/canopen/frame.hpp"
#include "vdcbus/canopen/sdo_abort.hpp"
#include "vdcbus/canopen/sdo_client.hpp"
#include "vdcbus/drivers/can_transport.hpp"

namespace vdc::canopen {

// One frame out. Never allocates.
drv::Status send_frame(drv::Transport& t, const Frame& f) noexcept;
// One frame in, waiting until `deadline` (absolute, rt::now_ns clock). Extended-id frames and
// frames longer than 8 bytes are skipped (CANopen here is 11-bit classic CAN). `stamp`: the
// kernel's receive time on the same clock. Never allocates.
drv::Status receive_frame(drv::Transport& t, drv::MonoNs deadline, Frame& f, drv::MonoNs* stamp = nullptr) noexcept;
// The same without waiting (timed_out: nothing queued).
drv::Status try_receive_frame(drv::Transport& t, Frame& f, drv::MonoNs* stamp = nullptr) noexcept;

// What a host needs of node `node`: EMCY, TPDO1-4, SDO responses, boot-up/heartbeat.
std::vector<drv::CanFilter> host_filters(std::uint8_t node);
// What a device needs: NMT, SYNC, RPDO1-4, SDO requests.
std::vector<drv::CanFilter> device_filters(std::uint8_t node);
drv::CanConfig classic_can_config(const std::string& interface, std::vector<drv::CanFilter> filters);

// An SDO transfer that ended in an abort (or a bus error): the message names node, object and
// the CiA 301 text of the code.
class SdoError : public std::runtime_error {
public:
    SdoError(AbortCode code, const std::string& what) : std::runtime_error(what), code_(code) {}
    AbortCode code() const noexcept { return code_; }

private:
    AbortCode code_;
};

// Runs one SDO transfer at a time to its end over a transport. Frames that are not this
// transfer's (PDOs, EMCY, heartbeats arriving meanwhile) go to `on_other` when set.
class BlockingSdo {
public:
    BlockingSdo(drv::Transport& t, std::uint8_t node, std::int64_t timeout_ns = 100'000'000);

    // Abort code (0 = done). upload fills `out`.
    AbortCode upload(std::uint16_t index, std::uint8_t sub, std::vector<std::uint8_t>& out);
    AbortCode download(std::uint16_t index, std::uint8_t sub, std::span<const std::uint8_t> data);

    // The same, throwing SdoError: "node 5: SDO read 0x6061:00 aborted: 0x06020000 object does
    // not exist in the object dictionary".
    std::uint32_t read_u32(std::uint16_t index, std::uint8_t sub);
    std::int32_t read_i8(std::uint16_t index, std::uint8_t sub) {
        return static_cast<std::int8_t>(read_u32(index, sub));
    }
    std::string read_string(std::uint16_t index, std::uint8_t sub);
    void write(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::size_t size);

    std::function<void(const Frame&, drv::MonoNs)> on_other;
    SdoClient& client() noexcept { return client_; }

private:
    AbortCode run(Frame first);

    drv::Transport& t_;
    SdoClient client_;
};

}  // namespace vdc::canopen
