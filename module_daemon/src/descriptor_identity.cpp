#include "vdcbus/module_daemon/descriptor_identity.hpp"

#include <sodium.h>

#include <stdexcept>

#include "vdcbus/robot/robot_file.hpp"

namespace vdc::moduled {

std::string descriptor_text(const ModuleDescriptor& descriptor) { return module_to_yaml(descriptor); }

std::array<std::uint8_t, 32> descriptor_hash(std::string_view text) {
    static_assert(crypto_generichash_BYTES == 32);
    if (sodium_init() < 0) throw std::runtime_error("libsodium could not be initialised (sodium_init failed)");
    std::array<std::uint8_t, 32> h{};
    crypto_generichash(h.data(), h.size(), reinterpret_cast<const unsigned char*>(text.data()), text.size(),
                       nullptr, 0);
    return h;
}

}  // namespace vdc::moduled
