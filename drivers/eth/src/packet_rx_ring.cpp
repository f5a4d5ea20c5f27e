#include "vdcbus/drivers/packet_rx_ring.hpp"

#include <linux/if_packet.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>

namespace vdc::drv {
namespace {

std::size_t next_pow2(std::size_t v) {
    std::size_t p = 1;
    while (p < v) p <<= 1;
    return p;
}

}  // namespace

PacketRxRing::~PacketRxRing() {
    if (base_) ::munmap(base_, bytes_);
}

int PacketRxRing::attach(int fd, std::size_t frames, int mtu) noexcept {
    if (base_ || frames == 0 || mtu <= 0) return EINVAL;
    int version = TPACKET_V2;
    if (setsockopt(fd, SOL_PACKET, PACKET_VERSION, &version, sizeof version) < 0) return errno;
    // Room for the V2 header, the kernel's 16-byte MAC alignment slack, the Ethernet header
    // (plus a VLAN tag) and the payload; a power of two so slots tile pages exactly.
    const std::size_t page = static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
    const std::size_t need = TPACKET_ALIGN(TPACKET2_HDRLEN) + 16 + 18 + static_cast<std::size_t>(mtu);
    const std::size_t frame_size = next_pow2(need);
    const std::size_t block_size = frame_size > page ? frame_size : page;
    const std::size_t per_block = block_size / frame_size;
    const std::size_t blocks = (frames + per_block - 1) / per_block;
    tpacket_req req{};
    req.tp_block_size = static_cast<unsigned>(block_size);
    req.tp_block_nr = static_cast<unsigned>(blocks);
    req.tp_frame_size = static_cast<unsigned>(frame_size);
    req.tp_frame_nr = static_cast<unsigned>(blocks * per_block);
    if (setsockopt(fd, SOL_PACKET, PACKET_RX_RING, &req, sizeof req) < 0) return errno;
    const std::size_t bytes = block_size * blocks;
    void* p = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_LOCKED, fd, 0);
    if (p == MAP_FAILED) p = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);  // RLIMIT_MEMLOCK
    if (p == MAP_FAILED) {
        const int e = errno;
        tpacket_req none{};
        setsockopt(fd, SOL_PACKET, PACKET_RX_RING, &none, sizeof none);  // back to recvmsg
        return e;
    }
    base_ = static_cast<std::uint8_t*>(p);
    bytes_ = bytes;
    frames_ = blocks * per_block;
    frame_size_ = frame_size;
    head_ = 0;
    return 0;
}

bool PacketRxRing::peek(RingFrame& out) const noexcept {
    auto* h = reinterpret_cast<tpacket2_hdr*>(slot(head_));
    // Acquire: the frame's bytes, written by the kernel before it set TP_STATUS_USER.
    if ((__atomic_load_n(&h->tp_status, __ATOMIC_ACQUIRE) & TP_STATUS_USER) == 0) return false;
    out.mac = slot(head_) + h->tp_mac;
    out.captured = h->tp_snaplen;
    out.wire = h->tp_len;
    out.realtime_ns = static_cast<std::int64_t>(h->tp_sec) * 1'000'000'000 + h->tp_nsec;
    return true;
}

void PacketRxRing::release() noexcept {
    auto* h = reinterpret_cast<tpacket2_hdr*>(slot(head_));
    __atomic_store_n(&h->tp_status, TP_STATUS_KERNEL, __ATOMIC_RELEASE);  // slot back to the kernel
    head_ = head_ + 1 == frames_ ? 0 : head_ + 1;
}

}  // namespace vdc::drv
