// SDO client against SDO server, in process: expedited and segmented upload and download, and
// every abort path (server-side refusals, toggle errors both ways, timeouts both ways, unknown
// command specifiers, the client's own checks).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "vdcbus/canopen/cob_id.hpp"
#include "vdcbus/canopen/object_dictionary.hpp"
#include "vdcbus/canopen/sdo_client.hpp"
#include "vdcbus/canopen/sdo_protocol.hpp"
#include "vdcbus/canopen/sdo_server.hpp"

using namespace vdc::canopen;

namespace {

constexpr std::uint8_t kNode = 5;
constexpr std::int64_t kMs = 1'000'000;

ObjectDictionary test_dictionary() {
    ObjectDictionary od;
    od.add(0x1000, 0, DataType::uint32, Access::ro, 0x00020192, "device type");
    od.add(0x1017, 0, DataType::uint16, Access::rw, 100, "producer heartbeat time");
    od.add(0x2000, 0, DataType::uint8, Access::wo, 0, "write only");
    od.add(0x2002, 0, DataType::int8, Access::rw, 0, "rw int8");
    od.add(0x2003, 0, DataType::uint32, Access::rw, 0, "general error on 13");
    od.add_string(0x1008, 0, Access::ro, "vdc-drive-sim CiA 402", 32, "device name");
    od.add_string(0x2001, 0, Access::rw, "", 40, "user text");
    od.add_string(0x2004, 0, Access::ro, "", 8, "empty");
    od.add(0x1018, 0, DataType::uint8, Access::constant, 4, "identity");
    od.add(0x1018, 1, DataType::uint32, Access::ro, 0x12345678, "vendor id");
    od.set_write_hook([](const ObjectEntry& e, std::span<const std::uint8_t> d) -> AbortCode {
        if (e.index == 0x2002 && static_cast<std::int8_t>(d[0]) < 0) return abort_code::value_too_low;
        if (e.index == 0x2003 && get_le(d) == 13) return abort_code::general;
        return abort_code::none;
    });
    return od;
}

// Runs a transfer to its end: each frame goes to the other side until nobody answers.
struct Link {
    ObjectDictionary od = test_dictionary();
    SdoServer server{od, kNode, 500 * kMs};
    SdoClient client{kNode, 100 * kMs};
    std::int64_t now = 1'000 * kMs;
    int requests = 0;

    void run(Frame request) {
        for (int guard = 0; guard < 1000; ++guard) {
            EXPECT_EQ(request.id, cob::sdo_rx(kNode));
            EXPECT_EQ(request.len, 8);
            ++requests;
            const auto response = server.on_request(request, now);
            if (!response) return;
            EXPECT_EQ(response->id, cob::sdo_tx(kNode));
            const auto next = client.on_response(*response, now);
            if (!next) return;
            request = *next;
        }
        FAIL() << "transfer did not end";
    }
    std::vector<std::uint8_t> upload(std::uint16_t i, std::uint8_t s) {
        run(client.start_upload(i, s, now));
        return {client.data().begin(), client.data().end()};
    }
    void download(std::uint16_t i, std::uint8_t s, std::vector<std::uint8_t> d) {
        run(client.start_download(i, s, d, now));
    }
};

std::vector<std::uint8_t> bytes(std::string_view s) { return {s.begin(), s.end()}; }

}  // namespace

TEST(SdoAbortCodes, TextsFollowCia301) {
    EXPECT_STREQ(abort_code_text(0x06020000), "object does not exist in the object dictionary");
    EXPECT_STREQ(abort_code_text(0x06090011), "sub-index does not exist");
    EXPECT_STREQ(abort_code_text(0x05040000), "SDO protocol timed out");
    EXPECT_STREQ(abort_code_text(0x06010002), "attempt to write a read only object");
    EXPECT_STREQ(abort_code_text(0x06010001), "attempt to read a write only object");
    EXPECT_STREQ(abort_code_text(0x06070010), "data type does not match, length of service parameter does not match");
    EXPECT_STREQ(abort_code_text(0x05030000), "toggle bit not alternated");
    EXPECT_STREQ(abort_code_text(0x08000000), "general error");
    EXPECT_STREQ(abort_code_text(0x05040001), "client/server command specifier not valid or unknown");
    EXPECT_STREQ(abort_code_text(0x06090030), "invalid value for parameter (download only)");
    EXPECT_STREQ(abort_code_text(0x08000022),
                 "data cannot be transferred or stored to the application because of the present device state");
    EXPECT_STREQ(abort_code_text(0x12345678), "unknown abort code");
    EXPECT_EQ(describe_abort(0x06020000), "0x06020000 object does not exist in the object dictionary");
}

TEST(Sdo, ExpeditedUploadOfEachSize) {
    Link l;
    EXPECT_EQ(l.upload(0x1000, 0), (std::vector<std::uint8_t>{0x92, 0x01, 0x02, 0x00}));
    EXPECT_EQ(l.client.state(), SdoState::done);
    EXPECT_EQ(l.client.value(), 0x00020192u);
    EXPECT_EQ(l.requests, 1);
    EXPECT_EQ(l.upload(0x1017, 0), (std::vector<std::uint8_t>{100, 0}));
    EXPECT_EQ(l.upload(0x1018, 0), (std::vector<std::uint8_t>{4}));
    EXPECT_EQ(l.server.counters().uploads, 3u);
}

TEST(Sdo, ExpeditedFramesAreTheCia301Bytes) {
    ObjectDictionary od = test_dictionary();
    SdoServer server(od, kNode);
    SdoClient client(kNode);
    const Frame up = client.start_upload(0x1000, 0, 0);
    EXPECT_EQ(up, make_frame(0x605, {0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0}));
    EXPECT_EQ(*server.on_request(up, 0), make_frame(0x585, {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00}));
    const std::uint8_t v[2] = {0x2C, 0x01};
    const Frame down = client.start_download(0x1017, 0, v, 0);
    EXPECT_EQ(down, make_frame(0x605, {0x2B, 0x17, 0x10, 0x00, 0x2C, 0x01, 0, 0}));
    EXPECT_EQ(*server.on_request(down, 0), make_frame(0x585, {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0}));
    EXPECT_EQ(od.get(0x1017, 0), 300u);
}

TEST(Sdo, ExpeditedDownloadStoresTheValue) {
    Link l;
    l.download(0x1017, 0, {0xE8, 0x03});
    EXPECT_EQ(l.client.state(), SdoState::done);
    EXPECT_EQ(l.od.get(0x1017, 0), 1000u);
    l.download(0x2002, 0, {0x05});
    EXPECT_EQ(l.od.get_signed(0x2002, 0), 5);
}

TEST(Sdo, SegmentedUploadAlternatesTheToggleBit) {
    Link l;
    const auto d = l.upload(0x1008, 0);
    EXPECT_EQ(l.client.state(), SdoState::done) << describe_abort(l.client.abort_code());
    EXPECT_EQ(std::string(d.begin(), d.end()), "vdc-drive-sim CiA 402");
    // 21 bytes: initiate + 3 segments of 7.
    EXPECT_EQ(l.requests, 4);
    EXPECT_EQ(l.server.counters().segmented, 1u);
}

TEST(Sdo, SegmentedFramesAreTheCia301Bytes) {
    ObjectDictionary od = test_dictionary();
    SdoServer server(od, kNode);
    SdoClient client(kNode);
    auto r = server.on_request(client.start_upload(0x1008, 0, 0), 0);
    EXPECT_EQ(*r, make_frame(0x585, {0x41, 0x08, 0x10, 0x00, 21, 0, 0, 0}));
    auto q = client.on_response(*r, 0);
    EXPECT_EQ(*q, make_frame(0x605, {0x60, 0, 0, 0, 0, 0, 0, 0}));
    r = server.on_request(*q, 0);
    EXPECT_EQ(*r, make_frame(0x585, {0x00, 'v', 'd', 'c', '-', 'd', 'r', 'i'}));
    q = client.on_response(*r, 0);
    EXPECT_EQ(*q, make_frame(0x605, {0x70, 0, 0, 0, 0, 0, 0, 0}));
    r = server.on_request(*q, 0);
    EXPECT_EQ(*r, make_frame(0x585, {0x10, 'v', 'e', '-', 's', 'i', 'm', ' '}));
    q = client.on_response(*r, 0);
    r = server.on_request(*q, 0);
    // Last segment: 7 bytes, c = 1, toggle 0.
    EXPECT_EQ(*r, make_frame(0x585, {0x01, 'C', 'i', 'A', ' ', '4', '0', '2'}));
    EXPECT_FALSE(client.on_response(*r, 0));
    EXPECT_EQ(client.state(), SdoState::done);
}

TEST(Sdo, SegmentedUploadOfAnEmptyString) {
    Link l;
    const auto d = l.upload(0x2004, 0);
    EXPECT_EQ(l.client.state(), SdoState::done);
    EXPECT_TRUE(d.empty());
}

TEST(Sdo, SegmentedDownloadOfEachLength) {
    for (std::size_t n : {5u, 7u, 8u, 14u, 15u, 40u}) {
        Link l;
        std::string text;
        for (std::size_t i = 0; i < n; ++i) text += static_cast<char>('a' + i % 26);
        l.download(0x2001, 0, bytes(text));
        EXPECT_EQ(l.client.state(), SdoState::done) << n << ": " << describe_abort(l.client.abort_code());
        const ObjectEntry* e = l.od.find(0x2001, 0);
        EXPECT_EQ(std::string(e->bytes().begin(), e->bytes().end()), text);
        EXPECT_EQ(l.requests, 1 + static_cast<int>((n + 6) / 7));
        // and read back
        const auto back = l.upload(0x2001, 0);
        EXPECT_EQ(std::string(back.begin(), back.end()), text);
    }
}

TEST(Sdo, SegmentedDownloadFramesAreTheCia301Bytes) {
    ObjectDictionary od = test_dictionary();
    SdoServer server(od, kNode);
    SdoClient client(kNode);
    const auto text = bytes("abcdefghij");  // 10 bytes: 7 + 3
    const Frame init = client.start_download(0x2001, 0, text, 0);
    EXPECT_EQ(init, make_frame(0x605, {0x21, 0x01, 0x20, 0x00, 10, 0, 0, 0}));
    auto r = server.on_request(init, 0);
    EXPECT_EQ(*r, make_frame(0x585, {0x60, 0x01, 0x20, 0x00, 0, 0, 0, 0}));
    auto q = client.on_response(*r, 0);
    EXPECT_EQ(*q, make_frame(0x605, {0x00, 'a', 'b', 'c', 'd', 'e', 'f', 'g'}));
    r = server.on_request(*q, 0);
    EXPECT_EQ(*r, make_frame(0x585, {0x20, 0, 0, 0, 0, 0, 0, 0}));
    q = client.on_response(*r, 0);
    // toggle 1, n = 4 unused bytes, c = 1: 0x10 | 4 << 1 | 1 = 0x19
    EXPECT_EQ(*q, make_frame(0x605, {0x19, 'h', 'i', 'j', 0, 0, 0, 0}));
    r = server.on_request(*q, 0);
    EXPECT_EQ(*r, make_frame(0x585, {0x30, 0, 0, 0, 0, 0, 0, 0}));
    EXPECT_FALSE(client.on_response(*r, 0));
    EXPECT_EQ(client.state(), SdoState::done);
}

struct AbortCase {
    const char* what;
    bool upload;
    std::uint16_t index;
    std::uint8_t sub;
    std::vector<std::uint8_t> data;
    AbortCode expected;
};

TEST(Sdo, ServerRefusalsReachTheClientWithTheirCode) {
    const AbortCase cases[] = {
        {"no object (upload)", true, 0x3000, 0, {}, 0x06020000},
        {"no object (download)", false, 0x3000, 0, {1}, 0x06020000},
        {"no sub-index", true, 0x1018, 7, {}, 0x06090011},
        {"no sub-index (download)", false, 0x1018, 9, {1, 2, 3, 4}, 0x06090011},
        {"read only", false, 0x1000, 0, {1, 2, 3, 4}, 0x06010002},
        {"constant", false, 0x1018, 0, {1}, 0x06010002},
        {"write only", true, 0x2000, 0, {}, 0x06010001},
        {"length (expedited, 1 of 2)", false, 0x1017, 0, {1}, 0x06070010},
        {"length (expedited, 4 of 2)", false, 0x1017, 0, {1, 2, 3, 4}, 0x06070010},
        {"length (segmented into a u32)", false, 0x2003, 0, {1, 2, 3, 4, 5, 6}, 0x06070010},
        {"length (segmented into a u16)", false, 0x1017, 0, {1, 2, 3, 4, 5, 6}, 0x06070010},
        {"string too long", false, 0x2001, 0, std::vector<std::uint8_t>(41, 'x'), 0x06070012},
        {"value refused by the device", false, 0x2002, 0, {0xFF}, 0x06090032},
        {"general error", false, 0x2003, 0, {13, 0, 0, 0}, 0x08000000},
    };
    for (const auto& c : cases) {
        Link l;
        if (c.upload) l.upload(c.index, c.sub);
        else l.download(c.index, c.sub, c.data);
        EXPECT_EQ(l.client.state(), SdoState::aborted) << c.what;
        EXPECT_TRUE(l.client.aborted_by_server()) << c.what;
        EXPECT_EQ(l.client.abort_code(), c.expected) << c.what << ": got " << describe_abort(l.client.abort_code());
        EXPECT_EQ(l.server.counters().aborts_sent, 1u) << c.what;
    }
}

TEST(Sdo, RefusedWritesLeaveTheValue) {
    Link l;
    l.download(0x1017, 0, {1});
    EXPECT_EQ(l.od.get(0x1017, 0), 100u);
    l.download(0x2002, 0, {0xFF});
    EXPECT_EQ(l.od.get_signed(0x2002, 0), 0);
}

TEST(Sdo, AbortFrameCarriesIndexSubAndCode) {
    ObjectDictionary od = test_dictionary();
    SdoServer server(od, kNode);
    const auto r = server.on_request(make_frame(0x605, {0x40, 0x00, 0x30, 0x02, 0, 0, 0, 0}), 0);
    EXPECT_EQ(*r, make_frame(0x585, {0x80, 0x00, 0x30, 0x02, 0x00, 0x00, 0x02, 0x06}));
}

TEST(Sdo, ServerDetectsAToggleErrorOfTheClient) {
    ObjectDictionary od = test_dictionary();
    SdoServer server(od, kNode);
    ASSERT_TRUE(server.on_request(make_frame(0x605, {0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0}), 0));
    // First upload segment request with toggle 1 instead of 0.
    const auto r = server.on_request(make_frame(0x605, {0x70, 0, 0, 0, 0, 0, 0, 0}), 0);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->data[0], 0x80);
    EXPECT_EQ(get_u32(&r->data[4]), abort_code::toggle_bit);
    EXPECT_EQ(sdo::frame_index(*r), 0x1008);
    EXPECT_FALSE(server.busy());
    // Download: the second segment repeats toggle 0.
    ASSERT_TRUE(server.on_request(make_frame(0x605, {0x21, 0x01, 0x20, 0x00, 14, 0, 0, 0}), 0));
    ASSERT_EQ(server.on_request(make_frame(0x605, {0x00, 1, 2, 3, 4, 5, 6, 7}), 0)->data[0], 0x20);
    const auto r2 = server.on_request(make_frame(0x605, {0x01, 1, 2, 3, 4, 5, 6, 7}), 0);
    EXPECT_EQ(get_u32(&r2->data[4]), abort_code::toggle_bit);
}

TEST(Sdo, ClientDetectsAToggleErrorOfTheServer) {
    SdoClient client(kNode);
    client.start_upload(0x1008, 0, 0);
    ASSERT_TRUE(client.on_response(make_frame(0x585, {0x41, 0x08, 0x10, 0x00, 21, 0, 0, 0}), 0));
    ASSERT_TRUE(client.on_response(make_frame(0x585, {0x00, 1, 2, 3, 4, 5, 6, 7}), 0));
    // The second segment must carry toggle 1; a server repeating 0 is aborted.
    const auto a = client.on_response(make_frame(0x585, {0x00, 1, 2, 3, 4, 5, 6, 7}), 0);
    ASSERT_TRUE(a);
    EXPECT_EQ(*a, make_frame(0x605, {0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x03, 0x05}));
    EXPECT_EQ(client.state(), SdoState::aborted);
    EXPECT_EQ(client.abort_code(), abort_code::toggle_bit);
    EXPECT_FALSE(client.aborted_by_server());

    // Download: the server's segment response with the wrong toggle.
    const auto text = bytes("0123456789ABCDEF");
    client.start_download(0x2001, 0, text, 0);
    ASSERT_TRUE(client.on_response(make_frame(0x585, {0x60, 0x01, 0x20, 0x00, 0, 0, 0, 0}), 0));
    const auto b = client.on_response(make_frame(0x585, {0x30, 0, 0, 0, 0, 0, 0, 0}), 0);
    ASSERT_TRUE(b);
    EXPECT_EQ(get_u32(&b->data[4]), abort_code::toggle_bit);
}

TEST(Sdo, ClientTimesOutAndSendsTheAbort) {
    SdoClient client(kNode, 100 * kMs);
    client.start_upload(0x1000, 0, 0);
    EXPECT_FALSE(client.poll(100 * kMs - 1));
    EXPECT_EQ(client.state(), SdoState::busy);
    const auto a = client.poll(100 * kMs);
    ASSERT_TRUE(a);
    EXPECT_EQ(*a, make_frame(0x605, {0x80, 0x00, 0x10, 0x00, 0x00, 0x00, 0x04, 0x05}));
    EXPECT_EQ(client.state(), SdoState::aborted);
    EXPECT_EQ(client.abort_code(), abort_code::timeout);
    EXPECT_FALSE(client.poll(200 * kMs));  // once
    // A response that arrives too late changes nothing.
    EXPECT_FALSE(client.on_response(make_frame(0x585, {0x43, 0x00, 0x10, 0x00, 1, 2, 3, 4}), 300 * kMs));
    EXPECT_EQ(client.state(), SdoState::aborted);
}

TEST(Sdo, TimeoutCountsFromTheLastSegment) {
    SdoClient client(kNode, 100 * kMs);
    client.start_upload(0x1008, 0, 0);
    client.on_response(make_frame(0x585, {0x41, 0x08, 0x10, 0x00, 21, 0, 0, 0}), 90 * kMs);
    EXPECT_FALSE(client.poll(150 * kMs));
    EXPECT_TRUE(client.poll(190 * kMs));
}

TEST(Sdo, ServerTimesOutASilentSegmentedClient) {
    ObjectDictionary od = test_dictionary();
    SdoServer server(od, kNode, 500 * kMs);
    ASSERT_TRUE(server.on_request(make_frame(0x605, {0x21, 0x01, 0x20, 0x00, 14, 0, 0, 0}), 0));
    EXPECT_TRUE(server.busy());
    EXPECT_FALSE(server.poll(499 * kMs));
    const auto a = server.poll(500 * kMs);
    ASSERT_TRUE(a);
    EXPECT_EQ(*a, make_frame(0x585, {0x80, 0x01, 0x20, 0x00, 0x00, 0x00, 0x04, 0x05}));
    EXPECT_FALSE(server.busy());
    EXPECT_EQ(server.counters().timeouts, 1u);
    // A late segment is answered with "command specifier" (no transfer in progress).
    const auto r = server.on_request(make_frame(0x605, {0x00, 1, 2, 3, 4, 5, 6, 7}), 600 * kMs);
    EXPECT_EQ(get_u32(&r->data[4]), abort_code::command_specifier);
}

TEST(Sdo, UnknownAndBlockCommandSpecifiersAreAborted) {
    ObjectDictionary od = test_dictionary();
    SdoServer server(od, kNode);
    for (std::uint8_t b0 : {0xA0, 0xC0, 0xE0}) {  // block upload, block download, reserved
        const auto r = server.on_request(make_frame(0x605, {b0, 0x00, 0x10, 0x00, 0, 0, 0, 0}), 0);
        ASSERT_TRUE(r);
        EXPECT_EQ(get_u32(&r->data[4]), abort_code::command_specifier) << int(b0);
    }
    SdoClient client(kNode);
    client.start_upload(0x1000, 0, 0);
    // A download response to an upload request.
    const auto a = client.on_response(make_frame(0x585, {0x60, 0x00, 0x10, 0x00, 0, 0, 0, 0}), 0);
    EXPECT_EQ(get_u32(&a->data[4]), abort_code::command_specifier);
}

TEST(Sdo, ClientChecksTheMultiplexerAndTheSize) {
    SdoClient client(kNode);
    client.start_upload(0x1000, 0, 0);
    auto a = client.on_response(make_frame(0x585, {0x43, 0x01, 0x10, 0x00, 1, 2, 3, 4}), 0);
    EXPECT_EQ(client.abort_code(), abort_code::general);
    // Segments that exceed the announced size.
    client.start_upload(0x1008, 0, 0);
    client.on_response(make_frame(0x585, {0x41, 0x08, 0x10, 0x00, 5, 0, 0, 0}), 0);
    a = client.on_response(make_frame(0x585, {0x01, 1, 2, 3, 4, 5, 6, 7}), 0);
    ASSERT_TRUE(a);
    EXPECT_EQ(client.abort_code(), abort_code::length_mismatch);
    // A size above the client's buffer.
    client.start_upload(0x1008, 0, 0);
    a = client.on_response(make_frame(0x585, {0x41, 0x08, 0x10, 0x00, 0x00, 0x10, 0, 0}), 0);
    EXPECT_EQ(client.abort_code(), abort_code::out_of_memory);
}

TEST(Sdo, ClientAbortReachesTheServer) {
    Link l;
    const Frame init = l.client.start_upload(0x1008, 0, l.now);
    const auto r = l.server.on_request(init, l.now);
    l.client.on_response(*r, l.now);
    EXPECT_TRUE(l.server.busy());
    EXPECT_FALSE(l.server.on_request(l.client.abort(abort_code::general), l.now));
    EXPECT_FALSE(l.server.busy());
    EXPECT_EQ(l.server.counters().aborts_received, 1u);
    EXPECT_EQ(l.server.counters().last_abort, abort_code::general);
}

TEST(Sdo, ShortHandTypedRequestsReadAsZeros) {
    // cansend 605#40001000 (4 bytes): an upload of 0x1000:00.
    ObjectDictionary od = test_dictionary();
    SdoServer server(od, kNode);
    const auto r = server.on_request(make_frame(0x605, {0x40, 0x00, 0x10, 0x00}), 0);
    EXPECT_EQ(*r, make_frame(0x585, {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00}));
    EXPECT_FALSE(server.on_request(make_frame(0x606, {0x40, 0x00, 0x10, 0x00}), 0));  // another node
}
