// What a module tells the master about itself in DISCOVERY_REPLY: its descriptor text (the
// canonical YAML a descriptor read returns, module_to_yaml) and that text's BLAKE2b-256 hash
// (docs/protocol.md §5.1). Pure: no I/O.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "vdcbus/core/module_descriptor.hpp"

namespace vdc::moduled {

// module_to_yaml(descriptor): parse_module_yaml gives the descriptor back exactly.
std::string descriptor_text(const ModuleDescriptor& descriptor);

// BLAKE2b-256 (libsodium crypto_generichash, no key). Throws std::runtime_error if libsodium
// cannot initialise.
std::array<std::uint8_t, 32> descriptor_hash(std::string_view text);

}  // namespace vdc::moduled
