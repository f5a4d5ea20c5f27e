#include <gtest/gtest.h>

#include <array>
#include <cstring>

#include "vdcbus/protocol/crc32c.hpp"
#include "vdcbus/protocol/management.hpp"

using namespace vdc::proto;

TEST(Management, DiscoveryRoundTrip) {
    std::array<std::uint8_t, 200> buf{};
    const Encoded rq = encode_discovery_request(buf, {3, 0, 1}, Profile::compact16);
    ASSERT_TRUE(rq.ok());
    const auto drq = decode_discovery_request(std::span(buf).first(rq.length));
    ASSERT_TRUE(drq.ok());
    EXPECT_EQ(drq.value.header.address, kBroadcast);

    DiscoveryReply v;
    v.name = fixed_text<32>("elbow-module");
    v.serial = fixed_text<16>("SN-000123");
    v.firmware_major = 1;
    v.firmware_minor = 4;
    v.firmware_patch = 2;
    v.descriptor_length = 2345;
    for (std::size_t i = 0; i < 32; ++i) v.descriptor_hash[i] = std::uint8_t(i * 7);
    v.profiles = kProfileCompact16Bit | kProfileFull32Bit;
    v.state = ModuleState::configured;
    const Encoded e = encode_discovery_reply(buf, {3, 0, 1}, Profile::compact16, kUnconfigured, v);
    ASSERT_TRUE(e.ok());
    EXPECT_EQ(e.length, message_length(92));
    const auto d = decode_discovery_reply(std::span(buf).first(e.length));
    ASSERT_TRUE(d.ok()) << to_string(d.error);
    EXPECT_EQ(std::string(d.value.body.name.data(), fixed_text_length(d.value.body.name)), "elbow-module");
    EXPECT_EQ(std::string(d.value.body.serial.data(), fixed_text_length(d.value.body.serial)), "SN-000123");
    EXPECT_EQ(d.value.body.firmware_minor, 4);
    EXPECT_EQ(d.value.body.descriptor_length, 2345u);
    EXPECT_EQ(d.value.body.descriptor_hash, v.descriptor_hash);
    EXPECT_EQ(d.value.body.state, ModuleState::configured);
    EXPECT_EQ(d.value.header.address, kUnconfigured);
}

TEST(Management, DescriptorReadAssemblesText) {
    // The master reads a descriptor in 100-byte chunks and gets the text back exactly.
    std::string text;
    for (int i = 0; i < 37; ++i) text += "link: {mass: " + std::to_string(i) + ".5}\n";
    const auto* t = reinterpret_cast<const std::uint8_t*>(text.data());
    std::string assembled;
    std::uint32_t offset = 0;
    while (offset < text.size()) {
        std::array<std::uint8_t, 64> rq{};
        const Encoded e = encode_descriptor_read_request(rq, {}, Profile::compact16, 2, {offset, 100});
        ASSERT_TRUE(e.ok());
        const auto req = decode_descriptor_read_request(std::span(rq).first(e.length));
        ASSERT_TRUE(req.ok());
        const std::size_t n = std::min<std::size_t>(req.value.body.length, text.size() - req.value.body.offset);
        std::array<std::uint8_t, 1200> rp{};
        const Encoded r = encode_descriptor_read_reply(
            rp, {}, Profile::compact16, 2, {req.value.body.offset, std::uint32_t(text.size()), {t + req.value.body.offset, n}});
        ASSERT_TRUE(r.ok());
        const auto rep = decode_descriptor_read_reply(std::span(rp).first(r.length));
        ASSERT_TRUE(rep.ok()) << to_string(rep.error);
        EXPECT_EQ(rep.value.body.total_length, text.size());
        assembled.append(reinterpret_cast<const char*>(rep.value.body.chunk.data()), rep.value.body.chunk.size());
        offset += std::uint32_t(rep.value.body.chunk.size());
    }
    EXPECT_EQ(assembled, text);
    std::array<std::uint8_t, 64> rq{};
    EXPECT_EQ(encode_descriptor_read_request(rq, {}, Profile::compact16, 2, {0, 0}).error, Error::bad_field);
    EXPECT_EQ(encode_descriptor_read_request(rq, {}, Profile::compact16, 2, {0, 1025}).error, Error::bad_field);
    std::array<std::uint8_t, 64> rp{};
    const std::uint8_t c[4] = {1, 2, 3, 4};
    EXPECT_EQ(encode_descriptor_read_reply(rp, {}, Profile::compact16, 2, {10, 12, {c, 4}}).error, Error::bad_field);
}

TEST(Management, ConfigureRoundTripExactScales) {
    Configure c;
    c.address = 5;
    c.profile = Profile::full32;
    c.session = 0xBEEF;
    c.cycle_rate_hz = 2000;
    c.scales.force = 123.456789;  // f64 on the wire: master and module agree to the bit
    std::array<std::uint8_t, 128> buf{};
    const Encoded e = encode_configure(buf, {}, Profile::compact16, kUnconfigured, c);
    ASSERT_TRUE(e.ok());
    const auto d = decode_configure(std::span(buf).first(e.length));
    ASSERT_TRUE(d.ok()) << to_string(d.error);
    EXPECT_EQ(d.value.body.address, 5);
    EXPECT_EQ(d.value.body.profile, Profile::full32);
    EXPECT_EQ(d.value.body.session, 0xBEEF);
    EXPECT_EQ(d.value.body.cycle_rate_hz, 2000u);
    EXPECT_EQ(d.value.body.scales.force, 123.456789);
    EXPECT_EQ(d.value.body.scales.position, c.scales.position);
    Configure bad = c;
    bad.session = 0;
    EXPECT_EQ(encode_configure(buf, {}, Profile::compact16, 0, bad).error, Error::bad_field);
    bad = c;
    bad.scales.moment = -1;
    EXPECT_EQ(encode_configure(buf, {}, Profile::compact16, 0, bad).error, Error::bad_field);
    bad = c;
    bad.address = kBroadcast;
    EXPECT_EQ(encode_configure(buf, {}, Profile::compact16, 0, bad).error, Error::bad_field);
}

TEST(Management, StateCommandAndStatusReport) {
    std::array<std::uint8_t, 64> buf{};
    for (auto cmd : {StateCommandCode::enable, StateCommandCode::disable, StateCommandCode::stop, StateCommandCode::reset}) {
        const Encoded e = encode_state_command(buf, {9, 1, 2}, Profile::compact16, kBroadcast, cmd);
        ASSERT_TRUE(e.ok());
        const auto d = decode_state_command(std::span(buf).first(e.length));
        ASSERT_TRUE(d.ok());
        EXPECT_EQ(d.value.body, cmd);
    }
    StatusReport s;
    s.state = ModuleState::fault;
    s.reason = ReportReason::fault_raised;
    s.result = ReportResult::accepted;
    s.fault_bits = fault::over_temperature | fault::cycle_watchdog;
    s.saturation_count = 17;
    const Encoded e = encode_status_report(buf, {9, 1, 4 | kStatusFault}, Profile::compact16, 3, s);
    ASSERT_TRUE(e.ok());
    const auto d = decode_status_report(std::span(buf).first(e.length));
    ASSERT_TRUE(d.ok());
    EXPECT_EQ(d.value.body.state, ModuleState::fault);
    EXPECT_EQ(d.value.body.fault_bits, fault::over_temperature | fault::cycle_watchdog);
    EXPECT_EQ(d.value.body.saturation_count, 17u);
    EXPECT_EQ(d.value.header.status & kStatusFault, kStatusFault);
    s.state = static_cast<ModuleState>(9);
    EXPECT_EQ(encode_status_report(buf, {}, Profile::compact16, 3, s).error, Error::bad_field);
}

// DIAGNOSTICS: the request is empty and carries the asker's token in `cycle`; the reply's
// fixed layout round-trips every field, and a state or flag outside the defined ones is refused
// both ways (a newer module's extra flag must not be read as something it is not).
TEST(Management, DiagnosticsRoundTripAndRefuseUndefinedValues) {
    using namespace vdc::proto;
    std::array<std::uint8_t, 256> buf{};
    Encoded e = encode_diagnostics_request(buf, {0xBEEF, 0, 1}, Profile::compact16, kBroadcast);
    ASSERT_TRUE(e.ok());
    EXPECT_EQ(e.length, message_length(0));
    const auto q = decode_diagnostics_request(std::span(buf).first(e.length));
    ASSERT_TRUE(q.ok());
    EXPECT_EQ(q.value.header.cycle, 0xBEEFu);
    EXPECT_EQ(q.value.header.address, kBroadcast);

    DiagnosticsReply r;
    r.state = ModuleState::fault;
    r.flags = kDiagOwned | kDiagConfirmed;
    r.session = 0x4321;
    r.fault_bits = fault::cycle_watchdog | fault::position_limit;
    r.saturation_count = 5;
    r.owner = {2, 0x76, 0x64, 0x63, 0, 9};
    r.watchdog_periods = 50;
    for (std::size_t i = 0; i < diag::count; ++i) r.counters[i] = 0xFFFFFF00u + static_cast<std::uint32_t>(i);
    e = encode_diagnostics_reply(buf, {0xBEEF, 0x4321, 4 | kStatusFault}, Profile::full32, 7, r);
    ASSERT_TRUE(e.ok());
    EXPECT_EQ(e.length, message_length(20 + 4 * diag::count));
    const auto d = decode_diagnostics_reply(std::span(buf).first(e.length));
    ASSERT_TRUE(d.ok());
    EXPECT_EQ(d.value.header.address, 7);
    EXPECT_EQ(d.value.body.state, ModuleState::fault);
    EXPECT_EQ(d.value.body.flags, kDiagOwned | kDiagConfirmed);
    EXPECT_EQ(d.value.body.session, 0x4321);
    EXPECT_EQ(d.value.body.fault_bits, fault::cycle_watchdog | fault::position_limit);
    EXPECT_EQ(d.value.body.saturation_count, 5u);
    EXPECT_EQ(d.value.body.owner, r.owner);
    EXPECT_EQ(d.value.body.watchdog_periods, 50);
    EXPECT_EQ(d.value.body.counters, r.counters);
    EXPECT_STREQ(diagnostic_counter_name(diag::frames), "frames");
    EXPECT_STREQ(diagnostic_counter_name(diag::hardware_faults), "hardware_faults");
    EXPECT_STREQ(to_string(ModuleState::stopped), "stopped");

    r.flags = 0x04;
    EXPECT_EQ(encode_diagnostics_reply(buf, {}, Profile::compact16, 7, r).error, Error::bad_field);
    r.flags = 0;
    r.state = static_cast<ModuleState>(5);
    EXPECT_EQ(encode_diagnostics_reply(buf, {}, Profile::compact16, 7, r).error, Error::bad_field);
    // The same refusal on the receiving side: patch the state byte of a valid reply, fix its CRC.
    r.state = ModuleState::enabled;
    e = encode_diagnostics_reply(buf, {}, Profile::compact16, 7, r);
    ASSERT_TRUE(e.ok());
    buf[kHeaderBytes] = 5;
    const std::uint32_t crc = crc32c(std::span(buf).first(e.length - kCrcBytes));
    for (int i = 0; i < 4; ++i) buf[e.length - 4 + i] = static_cast<std::uint8_t>(crc >> (24 - 8 * i));
    EXPECT_EQ(decode_diagnostics_reply(std::span(buf).first(e.length)).error, Error::bad_field);
}

// The master's stop message and the daemon's log name fault bits with this: each bit by its
// wire name, in bit order, unknown bits by number (a newer module's bit is still visible).
TEST(Management, FaultTextNamesEveryBit) {
    using namespace vdc::proto;
    EXPECT_EQ(fault_text(0), "none");
    EXPECT_EQ(fault_text(fault::cycle_watchdog), "cycle_watchdog");
    EXPECT_EQ(fault_text(0x10u), "cycle_watchdog");  // the value a STATUS_REPORT carries
    EXPECT_EQ(fault_text(fault::encoder | fault::non_finite), "encoder|non_finite");
    EXPECT_EQ(fault_text(fault::over_temperature | (1u << 31)), "over_temperature|bit31");
}
