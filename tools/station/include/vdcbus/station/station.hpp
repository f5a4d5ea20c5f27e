// An operator station on a vdcbus bus (vdc-scan, vdc-ctl): it asks modules and collects their
// answers, one request/answer exchange at a time, over any drv::Transport (raw Ethernet, CAN,
// the loopback in tests). Reading (discovery, descriptor, DIAGNOSTICS) changes nothing on a
// module; only command() does, and a module takes it only from its owning master's station
// (docs/protocol.md §5.4), so the station says beforehand whether it can be accepted.
#pragma once
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "vdcbus/drivers/transport.hpp"
#include "vdcbus/protocol/auth.hpp"
#include "vdcbus/protocol/management.hpp"

namespace vdc::station {

struct StationOptions {
    // With the bus key every request is tagged (with our identity) and every answer checked.
    std::optional<proto::AuthKey> key;
    drv::StationBytes identity;  // our station as tags name it (drv::station_bytes(local_address()))
    drv::Address all;            // where a request to every module goes (OpenedBus::all)
    std::int64_t reply_timeout_ns = 100'000'000;  // per try
    int tries = 3;
    std::uint16_t descriptor_chunk = 512;  // bytes per DESCRIPTOR_READ (≤ what one frame carries)
    proto::Profile profile = proto::Profile::compact16;  // header profile of our requests
};

// One module that answered DISCOVERY, and what was read of it.
struct FoundModule {
    drv::Address station;      // its MAC (Ethernet) or node id (CAN)
    std::uint8_t address = 0;  // the address it answered with (0: unconfigured on Ethernet)
    proto::DiscoveryReply discovery;
    std::optional<proto::DiagnosticsReply> diagnostics;
    std::optional<std::string> descriptor;
};

// What the station saw of others while it listened: a master that is cycling sends A requests
// and its modules answer them.
struct BusActivity {
    std::uint64_t a_requests = 0;  // A requests and A replies seen
    drv::Address master{};     // the source of the last A request
    std::uint16_t session = 0;  // its session
    std::uint64_t refused_tags = 0;  // answers whose tag did not check (with a key)
};

class Station {
public:
    Station(drv::Transport& transport, StationOptions options);

    // DISCOVERY_REQUEST to all; every distinct station that answers within `window_ns`, in
    // address order (then station order).
    std::vector<FoundModule> discover(std::int64_t window_ns);
    // DIAGNOSTICS_REQUEST to one module; nullopt with `why` after every try went unanswered.
    std::optional<proto::DiagnosticsReply> diagnostics(const FoundModule& m, std::string& why);
    // The whole descriptor text, chunk by chunk; nullopt with `why`.
    std::optional<std::string> descriptor(const FoundModule& m, std::string& why);
    // A STATE_COMMAND to one module with its session (from its DIAGNOSTICS_REPLY), and the
    // module's STATUS_REPORT answer; nullopt with `why` when none came. With a key only a RESET
    // can be sent (the takeover RESET, under the bus key with a nonce): every other command in
    // a keyed session needs the module key only its master has.
    std::optional<proto::StatusReport> command(const FoundModule& m, proto::StateCommandCode code,
                                               std::uint16_t session, std::string& why);
    // Listen for `window_ns` without sending (is a master cycling?).
    void listen(std::int64_t window_ns);

    const BusActivity& activity() const noexcept { return activity_; }
    drv::Address local_address() const noexcept { return transport_.local_address(); }

private:
    // Send `length` bytes of tx_ (tagged first with a key) to `to`.
    bool send(const drv::Address& to, std::size_t length, std::string& why, const proto::Nonce* nonce = nullptr);
    // Read frames until `deadline`; each checked one goes to `take(view, source)`, which
    // returns true when it was the awaited answer (the wait then ends).
    template <class Take>
    bool await(std::int64_t deadline, Take&& take);
    void note(const proto::MessageView& v, const drv::Address& source, const drv::Address& destination);

    drv::Transport& transport_;
    StationOptions o_;
    std::uint32_t token_;
    std::uint32_t sequence_ = 0;
    BusActivity activity_;
    std::vector<std::uint8_t> tx_, rx_;
};

// Whether `station` may command a module whose DIAGNOSTICS_REPLY is `d`: nullopt if yes, else why
// not, in words (another master owns it; with keys only a RESET of a faulted module).
std::optional<std::string> command_refusal(const proto::DiagnosticsReply& d, const drv::StationBytes& station,
                                           proto::StateCommandCode code, bool keyed);

}  // namespace vdc::station
