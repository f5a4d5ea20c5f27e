// PDO configuration as SDO writes, applied to a device's dictionary through the SDO server,
// and the device packing TPDOs / storing RPDOs by the mapping it was given.
#include <gtest/gtest.h>

#include "vdcbus/canopen/cia402.hpp"
#include "vdcbus/canopen/cia402_pdo.hpp"
#include "vdcbus/canopen/cob_id.hpp"
#include "vdcbus/canopen/device_pdo.hpp"
#include "vdcbus/canopen/pdo_mapping.hpp"
#include "vdcbus/canopen/sdo_client.hpp"
#include "vdcbus/canopen/sdo_server.hpp"

using namespace vdc::canopen;
namespace c4 = vdc::canopen::cia402;

namespace {
constexpr std::uint8_t kNode = 9;

ObjectDictionary drive_dictionary() {
    ObjectDictionary od;
    add_pdo_objects(od, kNode);
    od.add(c4::obj::controlword, 0, DataType::uint16, Access::rw, 0, "controlword", true);
    od.add(c4::obj::statusword, 0, DataType::uint16, Access::ro, 0x0240, "statusword", true);
    od.add(c4::obj::position_actual, 0, DataType::int32, Access::ro, 0, "position actual", true);
    od.add(c4::obj::velocity_actual, 0, DataType::int32, Access::ro, 0, "velocity actual", true);
    od.add(c4::obj::target_torque, 0, DataType::int16, Access::rw, 0, "target torque", true);
    od.add(c4::obj::torque_actual, 0, DataType::int16, Access::ro, 0, "torque actual", true);
    od.add(c4::obj::max_torque, 0, DataType::uint16, Access::rw, 3000, "max torque");  // not mappable
    od.set_write_hook([&od](const ObjectEntry& e, std::span<const std::uint8_t> d) {
        return check_pdo_parameter(od, e, d);
    });
    return od;
}

// Write through SDO as the host would; returns the abort code (0 = done).
AbortCode sdo_write(ObjectDictionary& od, const SdoWrite& w) {
    SdoServer server(od, kNode);
    SdoClient client(kNode);
    std::uint8_t b[4];
    put_u32(b, w.value);
    Frame req = client.start_download(w.index, w.sub, {b, w.size}, 0);
    for (;;) {
        const auto r = server.on_request(req, 0);
        if (!r) break;
        const auto n = client.on_response(*r, 0);
        if (!n) break;
        req = *n;
    }
    return client.state() == SdoState::done ? abort_code::none : client.abort_code();
}
}  // namespace

TEST(PdoMapping, EntriesEncodeAsIndexSubLength) {
    EXPECT_EQ(encode_map_entry({0x6040, 0x00, 16}), 0x60400010u);
    EXPECT_EQ(encode_map_entry({0x6064, 0x00, 32}), 0x60640020u);
    EXPECT_EQ(decode_map_entry(0x60770010), (PdoMapEntry{0x6077, 0, 16}));
}

TEST(PdoMapping, ConfigurationIsTheCia301Sequence) {
    const auto w = pdo_config_writes(c4::rpdo1_config(kNode));
    const std::vector<SdoWrite> expected = {
        {0x1400, 1, 0x80000209, 4},  // disable: bit 31
        {0x1400, 2, 255, 1},         // event-driven: acts on arrival
        {0x1600, 0, 0, 1},           // clear the count
        {0x1600, 1, 0x60400010, 4},  // controlword, 16 bit
        {0x1600, 2, 0x60710010, 4},  // target torque, 16 bit
        {0x1600, 0, 2, 1},           // count
        {0x1400, 1, 0x00000209, 4},  // enable
    };
    EXPECT_EQ(w, expected);
    const auto t1 = pdo_config_writes(c4::tpdo1_config(kNode));
    EXPECT_EQ(t1[0], (SdoWrite{0x1800, 1, 0x80000189, 4}));
    EXPECT_EQ(t1[3], (SdoWrite{0x1A00, 1, 0x60410010, 4}));
    EXPECT_EQ(t1[4], (SdoWrite{0x1A00, 2, 0x60640020, 4}));
    const auto t2 = pdo_config_writes(c4::tpdo2_config(kNode));
    EXPECT_EQ(t2[3], (SdoWrite{0x1A01, 1, 0x606C0020, 4}));
    EXPECT_EQ(t2[4], (SdoWrite{0x1A01, 2, 0x60770010, 4}));
    EXPECT_EQ(t2.back(), (SdoWrite{0x1801, 1, 0x00000289, 4}));
    EXPECT_EQ(to_string(t2.back()), "0x1801:01 = 0x00000289");
    EXPECT_EQ(pdo_disable_write(PdoDirection::tpdo, 3, kNode), (SdoWrite{0x1802, 1, 0x80000389, 4}));
    PdoConfig too_long{PdoDirection::tpdo, 1, 0x189, 1, {{0x6064, 0, 32}, {0x606C, 0, 32}, {0x6041, 0, 16}}};
    EXPECT_THROW(pdo_config_writes(too_long), std::invalid_argument);
}

TEST(DevicePdo, ConfiguredBySdoThenPackedAndUnpacked) {
    ObjectDictionary od = drive_dictionary();
    for (const auto& cfg : {c4::rpdo1_config(kNode), c4::tpdo1_config(kNode), c4::tpdo2_config(kNode)})
        for (const auto& w : pdo_config_writes(cfg)) ASSERT_EQ(sdo_write(od, w), 0u) << to_string(w);
    od.set(c4::obj::statusword, 0, 0x0237);
    od.set(c4::obj::position_actual, 0, static_cast<std::uint32_t>(-123456));
    od.set(c4::obj::velocity_actual, 0, 7890);
    od.set(c4::obj::torque_actual, 0, static_cast<std::uint16_t>(-250));
    const auto t1 = pack_tpdo(od, 1);
    ASSERT_TRUE(t1);
    EXPECT_EQ(*t1, make_frame(0x189, {0x37, 0x02, 0xC0, 0x1D, 0xFE, 0xFF}));
    const auto d1 = c4::decode_tpdo1(*t1);
    EXPECT_EQ(d1->statusword, 0x0237);
    EXPECT_EQ(d1->position, -123456);
    const auto d2 = c4::decode_tpdo2(*pack_tpdo(od, 2));
    EXPECT_EQ(d2->velocity, 7890);
    EXPECT_EQ(d2->torque, -250);
    EXPECT_FALSE(pack_tpdo(od, 3));  // not valid
    // The host's RPDO1 lands in 0x6040 / 0x6071.
    const auto r = unpack_rpdo(od, c4::encode(kNode, c4::Rpdo1{0x000F, -1234}));
    EXPECT_EQ(r.pdo, 1u);
    EXPECT_FALSE(r.length_error);
    EXPECT_EQ(od.get(c4::obj::controlword, 0), 0x000Fu);
    EXPECT_EQ(od.get_signed(c4::obj::target_torque, 0), -1234);
    EXPECT_EQ(unpack_rpdo(od, make_frame(0x209, {0x06, 0x00})).length_error, true);
    EXPECT_EQ(od.get(c4::obj::controlword, 0), 0x000Fu);  // a short RPDO is not processed
    EXPECT_EQ(unpack_rpdo(od, make_frame(0x309, {1, 2, 3, 4})).pdo, 0u);  // RPDO2 not valid
    EXPECT_EQ(c4::encode(kNode, c4::Rpdo1{0x000F, -1234}), make_frame(0x209, {0x0F, 0x00, 0x2E, 0xFB}));
}

TEST(DevicePdo, MappingChangesFollowTheRules) {
    ObjectDictionary od = drive_dictionary();
    // RPDO1 is valid by default: its mapping cannot change.
    EXPECT_EQ(sdo_write(od, {0x1600, 0, 0, 1}), abort_code::device_state);
    // A valid PDO cannot change its identifier.
    EXPECT_EQ(sdo_write(od, {0x1400, 1, 0x222, 4}), abort_code::invalid_value);
    EXPECT_EQ(sdo_write(od, {0x1400, 1, 0x80000209, 4}), 0u);
    // Entries only while the count is 0.
    EXPECT_EQ(sdo_write(od, {0x1600, 1, 0x60400010, 4}), 0u);
    EXPECT_EQ(sdo_write(od, {0x1600, 0, 1, 1}), 0u);
    EXPECT_EQ(sdo_write(od, {0x1600, 2, 0x60710010, 4}), abort_code::device_state);
    EXPECT_EQ(sdo_write(od, {0x1600, 0, 0, 1}), 0u);
    EXPECT_EQ(sdo_write(od, {0x1600, 2, 0x60720010, 4}), abort_code::not_mappable);  // max torque
    EXPECT_EQ(sdo_write(od, {0x1600, 2, 0x60410010, 4}), abort_code::not_mappable);  // read-only in an RPDO
    EXPECT_EQ(sdo_write(od, {0x1600, 2, 0x60710020, 4}), abort_code::not_mappable);  // wrong length
    EXPECT_EQ(sdo_write(od, {0x1600, 2, 0x70000010, 4}), abort_code::no_object);
    EXPECT_EQ(sdo_write(od, {0x1600, 0, 9, 1}), abort_code::value_too_high);
    // 32 + 32 + 16 bits in TPDO1: too long.
    EXPECT_EQ(sdo_write(od, {0x1800, 1, 0x80000189, 4}), 0u);
    EXPECT_EQ(sdo_write(od, {0x1A00, 1, 0x60640020, 4}), 0u);
    EXPECT_EQ(sdo_write(od, {0x1A00, 2, 0x606C0020, 4}), 0u);
    EXPECT_EQ(sdo_write(od, {0x1A00, 3, 0x60410010, 4}), 0u);
    EXPECT_EQ(sdo_write(od, {0x1A00, 0, 3, 1}), abort_code::pdo_length);
    EXPECT_EQ(sdo_write(od, {0x1A00, 0, 2, 1}), 0u);
    // Transmission types: synchronous only.
    EXPECT_EQ(sdo_write(od, {0x1800, 2, 241, 1}), abort_code::invalid_value);
    EXPECT_EQ(sdo_write(od, {0x1800, 2, 255, 1}), abort_code::invalid_value);
    EXPECT_EQ(sdo_write(od, {0x1800, 2, 4, 1}), 0u);
    // 29-bit identifiers are refused.
    EXPECT_EQ(sdo_write(od, {0x1800, 1, 0x20000189, 4}), abort_code::invalid_value);
}
