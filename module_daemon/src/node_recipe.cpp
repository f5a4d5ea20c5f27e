#include "vdcbus/module_daemon/node_recipe.hpp"

#include <stdexcept>

#include "vdcbus/module_daemon/descriptor_identity.hpp"
#include "vdcbus/protocol/management.hpp"

namespace vdc::moduled {

std::string spare_serial(std::string_view base, unsigned n) {
    const std::string suffix = "-r" + std::to_string(n);
    const std::size_t keep = suffix.size() < kMaxSerial ? kMaxSerial - suffix.size() : 0;
    return std::string(base.substr(0, keep)) + suffix;
}

NodeParts build_node(const ModuleDescriptor& descriptor, const NodeRecipe& recipe, std::string_view serial,
                     drv::JointHardware& joint, rt::SpscRing<TransitionRecord>* transitions, JointAtStart at_start) {
    if (descriptor.name.size() > kMaxName)
        throw std::invalid_argument("module " + descriptor.name + ": name longer than the " +
                                    std::to_string(kMaxName) + " bytes DISCOVERY_REPLY carries");
    if (serial.size() > kMaxSerial)
        throw std::invalid_argument("module " + descriptor.name + ": serial '" + std::string(serial) +
                                    "' longer than " + std::to_string(kMaxSerial) + " characters");
    for (const char c : serial)
        if (c < 0x20 || c > 0x7E)  // the field is ASCII, and spare_serial cuts it byte-wise
            throw std::invalid_argument("module " + descriptor.name + ": serial '" + std::string(serial) +
                                        "' is not printable ASCII");
    NodeParts p;
    p.descriptor_text = std::make_unique<const std::string>(descriptor_text(descriptor));
    NodeIdentity id;
    id.name = proto::fixed_text<32>(descriptor.name.c_str());
    id.serial = proto::fixed_text<16>(std::string(serial).c_str());
    id.descriptor_text = {reinterpret_cast<const std::uint8_t*>(p.descriptor_text->data()), p.descriptor_text->size()};
    id.descriptor_hash = descriptor_hash(*p.descriptor_text);
    p.node = std::make_unique<ModuleNode>(descriptor, recipe.gains, id, recipe.options, joint, transitions, at_start);
    return p;
}

}  // namespace vdc::moduled
