#include "vdcbus/protocol/config.hpp"

namespace vdc::proto {

std::string_view to_string(Profile p) noexcept {
    return kProfileNames[p == Profile::full32 ? 1 : 0];
}

std::optional<Profile> parse_profile(std::string_view name) noexcept {
    if (name == kProfileNames[0]) return Profile::compact16;
    if (name == kProfileNames[1]) return Profile::full32;
    return std::nullopt;
}

}  // namespace vdc::proto
