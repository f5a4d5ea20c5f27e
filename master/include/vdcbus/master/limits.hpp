// Fixed capacities of the master's real-time path: every per-cycle buffer is a std::array of
// this size, so a cycle never allocates whatever the chain length.
#pragma once
#include <cstddef>

namespace vdc::master {

constexpr std::size_t kMaxModules = 64;  // also the width of the per-cycle lost-reply bit mask (uint64_t)
constexpr std::size_t kFrameBytes = 1600;  // one Ethernet payload (MTU 1500) with room to spare
// The largest descriptor text the master reads from a module (start-up and recovery): a
// module's YAML is about 2 KiB; the bound keeps a broken or foreign module that announces
// gigabytes from making the master hold them.
constexpr std::size_t kMaxDescriptorBytes = 256 * 1024;

}  // namespace vdc::master
