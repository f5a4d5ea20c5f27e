// Fixed capacities of the master's real-time path: every per-cycle buffer is a std::array of
// this size, so a cycle never allocates whatever the chain length.
#pragma once
#include <cstddef>

namespace vdc::master {

constexpr std::size_t kMaxModules = 64;  // also the width of the per-cycle lost-reply bit mask (uint64_t)
constexpr std::size_t kFrameBytes = 1600;  // one Ethernet payload (MTU 1500) with room to spare

}  // namespace vdc::master
