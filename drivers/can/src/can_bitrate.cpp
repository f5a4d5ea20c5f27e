#include "vdcbus/drivers/can_bitrate.hpp"

#include <linux/can/netlink.h>
#include <linux/netlink.h>
#include <linux/rtnetlink.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cstring>

namespace vdc::drv {

namespace {

// The nested attributes of `rta` (IFLA_LINKINFO, IFLA_INFO_DATA), walked with the rtnetlink macros.
template <class F>
void for_each_attr(const rtattr* first, int len, F f) {
    for (const rtattr* a = first; RTA_OK(a, len); a = RTA_NEXT(a, len)) f(a);
}

}  // namespace

std::optional<CanBitrates> read_can_bitrates(const std::string& interface) {
    const unsigned index = if_nametoindex(interface.c_str());
    if (index == 0) return std::nullopt;
    const int fd = socket(AF_NETLINK, SOCK_RAW | SOCK_CLOEXEC, NETLINK_ROUTE);
    if (fd < 0) return std::nullopt;
    struct {
        nlmsghdr h;
        ifinfomsg i;
    } req{};
    req.h.nlmsg_len = NLMSG_LENGTH(sizeof(ifinfomsg));
    req.h.nlmsg_type = RTM_GETLINK;
    req.h.nlmsg_flags = NLM_F_REQUEST;
    req.h.nlmsg_seq = 1;
    req.i.ifi_family = AF_UNSPEC;
    req.i.ifi_index = static_cast<int>(index);
    std::optional<CanBitrates> out;
    alignas(nlmsghdr) std::array<char, 16384> buf{};
    const timeval tv{1, 0};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    if (send(fd, &req, req.h.nlmsg_len, 0) == static_cast<ssize_t>(req.h.nlmsg_len)) {
        const ssize_t n = recv(fd, buf.data(), buf.size(), 0);
        int len = static_cast<int>(n);
        for (auto* h = reinterpret_cast<nlmsghdr*>(buf.data()); n > 0 && NLMSG_OK(h, static_cast<unsigned>(len));
             h = NLMSG_NEXT(h, len)) {
            if (h->nlmsg_type != RTM_NEWLINK) continue;
            const auto* info = static_cast<const ifinfomsg*>(NLMSG_DATA(h));
            CanBitrates r;
            bool is_can = false;
            for_each_attr(IFLA_RTA(info), static_cast<int>(IFLA_PAYLOAD(h)), [&](const rtattr* a) {
                if (a->rta_type != IFLA_LINKINFO) return;
                for_each_attr(static_cast<const rtattr*>(RTA_DATA(a)), static_cast<int>(RTA_PAYLOAD(a)), [&](const rtattr* l) {
                    if (l->rta_type == IFLA_INFO_KIND)
                        is_can = std::strncmp(static_cast<const char*>(RTA_DATA(l)), "can", RTA_PAYLOAD(l)) == 0;
                    if (l->rta_type != IFLA_INFO_DATA) return;
                    for_each_attr(static_cast<const rtattr*>(RTA_DATA(l)), static_cast<int>(RTA_PAYLOAD(l)),
                                  [&](const rtattr* c) {
                                      if (RTA_PAYLOAD(c) < sizeof(can_bittiming)) return;
                                      can_bittiming bt;
                                      std::memcpy(&bt, RTA_DATA(c), sizeof bt);
                                      if (c->rta_type == IFLA_CAN_BITTIMING) r.arbitration = bt.bitrate;
                                      if (c->rta_type == IFLA_CAN_DATA_BITTIMING) r.data = bt.bitrate;
                                  });
                });
            });
            if (is_can && r.arbitration > 0) out = r;
        }
    }
    close(fd);
    return out;
}

}  // namespace vdc::drv
