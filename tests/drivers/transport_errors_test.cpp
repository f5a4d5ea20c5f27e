// Construction errors a user can cause must name the interface and say what to do.
// Unit tests: no privileges needed (the "not permitted" case drops CAP_NET_RAW in one thread;
// Linux capabilities are per thread).
#include <gtest/gtest.h>
#include <linux/capability.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <string>
#include <thread>

#include "vdcbus/drivers/can_transport.hpp"
#include "vdcbus/drivers/eth_transport.hpp"

using namespace vdc::drv;

namespace {
bool contains(const std::string& s, const std::string& sub) { return s.find(sub) != std::string::npos; }

// Drop CAP_NET_RAW and CAP_NET_ADMIN from this thread's effective set.
void drop_net_caps_in_this_thread() {
    __user_cap_header_struct hdr{_LINUX_CAPABILITY_VERSION_3, 0};
    __user_cap_data_struct data[2]{};
    ASSERT_EQ(syscall(SYS_capget, &hdr, data), 0);
    data[0].effective &= ~((1U << CAP_NET_RAW) | (1U << CAP_NET_ADMIN));
    ASSERT_EQ(syscall(SYS_capset, &hdr, data), 0);
}
}  // namespace

TEST(TransportErrors, EthNoSuchInterfaceNamesItAndSuggestsIpLink) {
    EthConfig cfg;
    cfg.interface = "vdcnosuch0";
    try {
        EthTransport t(cfg);
        FAIL() << "opened a nonexistent interface";
    } catch (const TransportError& e) {
        EXPECT_EQ(e.kind(), TransportError::Kind::no_such_interface);
        EXPECT_TRUE(contains(e.what(), "'vdcnosuch0'")) << e.what();
        EXPECT_TRUE(contains(e.what(), "ip link")) << e.what();
    }
}

TEST(TransportErrors, EthNotPermittedSaysSetcap) {
    std::string what;
    TransportError::Kind kind = TransportError::Kind::system;
    bool threw = false;
    std::thread t([&] {
        drop_net_caps_in_this_thread();
        EthConfig cfg;
        cfg.interface = "lo";  // exists in every network namespace
        try {
            EthTransport tr(cfg);
        } catch (const TransportError& e) {
            threw = true;
            kind = e.kind();
            what = e.what();
        }
    });
    t.join();
    ASSERT_TRUE(threw) << "a raw socket opened without CAP_NET_RAW";
    EXPECT_EQ(kind, TransportError::Kind::not_permitted) << what;
    EXPECT_TRUE(contains(what, "CAP_NET_RAW")) << what;
    EXPECT_TRUE(contains(what, "setcap cap_net_raw,cap_net_admin+ep")) << what;
}

TEST(TransportErrors, EthRejectsBadConfigBeforeTouchingTheKernel) {
    EthConfig cfg;
    cfg.interface = "lo";
    cfg.group = MacAddress{0x02, 0, 0, 0, 0, 1};  // unicast, not a group
    try {
        EthTransport t(cfg);
        FAIL();
    } catch (const TransportError& e) {
        EXPECT_EQ(e.kind(), TransportError::Kind::invalid_config);
        EXPECT_TRUE(contains(e.what(), "not a multicast address")) << e.what();
    }
    cfg.group.reset();
    cfg.interface = "an-interface-name-too-long";
    EXPECT_THROW(EthTransport t(cfg), TransportError);
}

// On a kernel without SocketCAN every CanTransport fails with the UML hint; on one with it, a
// missing interface is named. Either way the message says what to do.
TEST(TransportErrors, CanMissingKernelSupportOrInterfaceIsExplained) {
    const int probe = ::socket(AF_CAN, SOCK_RAW, 1 /* CAN_RAW */);
    const int probe_errno = errno;
    if (probe >= 0) ::close(probe);
    CanConfig cfg;
    cfg.interface = "vdcnocan0";
    try {
        CanTransport t(cfg);
        FAIL() << "opened a nonexistent CAN interface";
    } catch (const TransportError& e) {
        if (probe < 0 && (probe_errno == EAFNOSUPPORT || probe_errno == EPROTONOSUPPORT)) {
            EXPECT_EQ(e.kind(), TransportError::Kind::no_socketcan) << e.what();
            EXPECT_TRUE(contains(e.what(), "CONFIG_CAN")) << e.what();
            EXPECT_TRUE(contains(e.what(), "tools/uml/")) << e.what();
        } else {
            EXPECT_EQ(e.kind(), TransportError::Kind::no_such_interface) << e.what();
            EXPECT_TRUE(contains(e.what(), "'vdcnocan0'")) << e.what();
        }
    }
}

TEST(TransportErrors, SendErrnoMapsToDistinctStatuses) {
    // ENOBUFS (a full CAN/NIC TX queue) is distinct from a link that is gone.
    EXPECT_EQ(status_from_errno(ENOBUFS), Status::tx_queue_full);
    EXPECT_EQ(status_from_errno(EAGAIN), Status::tx_queue_full);
    EXPECT_EQ(status_from_errno(ENETDOWN), Status::link_down);
    EXPECT_EQ(status_from_errno(ENXIO), Status::link_down);
    EXPECT_EQ(status_from_errno(EMSGSIZE), Status::too_large);
    EXPECT_EQ(status_from_errno(EIO), Status::io_error);
    EXPECT_STREQ(to_string(Status::tx_queue_full), "transmit queue full (ENOBUFS)");
}
