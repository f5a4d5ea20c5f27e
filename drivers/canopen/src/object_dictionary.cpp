#include "vdcbus/canopen/object_dictionary.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>

#include "vdcbus/canopen/frame.hpp"

namespace vdc::canopen {

std::size_t fixed_size(DataType t) noexcept {
    switch (t) {
        case DataType::boolean:
        case DataType::int8:
        case DataType::uint8: return 1;
        case DataType::int16:
        case DataType::uint16: return 2;
        case DataType::int32:
        case DataType::uint32: return 4;
        default: return 0;
    }
}

bool is_signed(DataType t) noexcept { return t == DataType::int8 || t == DataType::int16 || t == DataType::int32; }

ObjectEntry& ObjectDictionary::insert(ObjectEntry e) {
    const auto at = std::lower_bound(entries_.begin(), entries_.end(), e.key(),
                                     [](const ObjectEntry& x, std::uint32_t k) { return x.key() < k; });
    if (at != entries_.end() && at->key() == e.key()) {
        char s[32];
        std::snprintf(s, sizeof s, "0x%04X:%02X", e.index, e.sub);
        throw std::invalid_argument(std::string("object ") + s + " added twice to the object dictionary");
    }
    return *entries_.insert(at, e);
}

ObjectEntry& ObjectDictionary::add(std::uint16_t index, std::uint8_t sub, DataType type, Access access,
                                   std::uint32_t value, const char* name, bool pdo_mappable) {
    const std::size_t n = fixed_size(type);
    if (n == 0) throw std::invalid_argument("ObjectDictionary::add: use add_string for strings and domains");
    ObjectEntry e;
    e.index = index;
    e.sub = sub;
    e.type = type;
    e.access = access;
    e.pdo_mappable = pdo_mappable;
    e.capacity = e.size = e.default_size = static_cast<std::uint8_t>(n);
    for (std::size_t i = 0; i < n; ++i) e.value[i] = static_cast<std::uint8_t>(value >> (8 * i));
    e.default_value = e.value;
    e.name = name;
    return insert(e);
}

ObjectEntry& ObjectDictionary::add_string(std::uint16_t index, std::uint8_t sub, Access access, std::string_view text,
                                          std::size_t capacity, const char* name, DataType type) {
    if (capacity > kMaxObjectBytes || text.size() > capacity)
        throw std::invalid_argument("ObjectDictionary::add_string: capacity above kMaxObjectBytes or text too long");
    ObjectEntry e;
    e.index = index;
    e.sub = sub;
    e.type = type;
    e.access = access;
    e.capacity = static_cast<std::uint8_t>(capacity);
    e.size = e.default_size = static_cast<std::uint8_t>(text.size());
    std::memcpy(e.value.data(), text.data(), text.size());
    e.default_value = e.value;
    e.name = name;
    return insert(e);
}

const ObjectEntry* ObjectDictionary::find(std::uint16_t index, std::uint8_t sub) const noexcept {
    const std::uint32_t k = (static_cast<std::uint32_t>(index) << 8) | sub;
    const auto at = std::lower_bound(entries_.begin(), entries_.end(), k,
                                     [](const ObjectEntry& x, std::uint32_t key) { return x.key() < key; });
    return at != entries_.end() && at->key() == k ? &*at : nullptr;
}

ObjectEntry* ObjectDictionary::find(std::uint16_t index, std::uint8_t sub) noexcept {
    return const_cast<ObjectEntry*>(static_cast<const ObjectDictionary*>(this)->find(index, sub));
}

bool ObjectDictionary::has_index(std::uint16_t index) const noexcept {
    const std::uint32_t k = static_cast<std::uint32_t>(index) << 8;
    const auto at = std::lower_bound(entries_.begin(), entries_.end(), k,
                                     [](const ObjectEntry& x, std::uint32_t key) { return x.key() < key; });
    return at != entries_.end() && at->index == index;
}

AbortCode ObjectDictionary::check_read(std::uint16_t index, std::uint8_t sub) const noexcept {
    const ObjectEntry* e = find(index, sub);
    if (!e) return has_index(index) ? abort_code::no_sub_index : abort_code::no_object;
    if (!readable(e->access)) return abort_code::read_write_only;
    return abort_code::none;
}

AbortCode ObjectDictionary::write(std::uint16_t index, std::uint8_t sub, std::span<const std::uint8_t> data) {
    ObjectEntry* e = find(index, sub);
    if (!e) return has_index(index) ? abort_code::no_sub_index : abort_code::no_object;
    if (!writable(e->access)) return abort_code::write_read_only;
    return write_entry(*e, data);
}

AbortCode ObjectDictionary::write_entry(ObjectEntry& e, std::span<const std::uint8_t> data) {
    if (fixed_size(e.type) != 0) {
        if (data.size() != e.capacity) return abort_code::length_mismatch;
    } else if (data.size() > e.capacity) {
        return abort_code::length_too_high;
    }
    if (hook_)
        if (const AbortCode c = hook_(e, data); c != abort_code::none) return c;
    std::memcpy(e.value.data(), data.data(), data.size());
    e.size = static_cast<std::uint8_t>(data.size());
    return abort_code::none;
}

std::uint32_t ObjectDictionary::get(std::uint16_t index, std::uint8_t sub) const noexcept {
    const ObjectEntry* e = find(index, sub);
    return e ? get_le(e->bytes()) : 0;
}

std::int32_t ObjectDictionary::get_signed(std::uint16_t index, std::uint8_t sub) const noexcept {
    const ObjectEntry* e = find(index, sub);
    if (!e) return 0;
    const std::uint32_t v = get_le(e->bytes());
    switch (e->type) {
        case DataType::int8: return static_cast<std::int8_t>(v);
        case DataType::int16: return static_cast<std::int16_t>(v);
        default: return static_cast<std::int32_t>(v);
    }
}

bool ObjectDictionary::set(std::uint16_t index, std::uint8_t sub, std::uint32_t value) noexcept {
    ObjectEntry* e = find(index, sub);
    if (!e || fixed_size(e->type) == 0) return false;
    for (std::size_t i = 0; i < e->capacity; ++i) e->value[i] = static_cast<std::uint8_t>(value >> (8 * i));
    return true;
}

bool ObjectDictionary::set_default(std::uint16_t index, std::uint8_t sub, std::uint32_t value) noexcept {
    if (!set(index, sub, value)) return false;
    ObjectEntry* e = find(index, sub);
    e->default_value = e->value;
    return true;
}

void ObjectDictionary::reset(std::uint16_t first, std::uint16_t last) noexcept {
    for (ObjectEntry& e : entries_)
        if (e.index >= first && e.index <= last) {
            e.value = e.default_value;
            e.size = e.default_size;
        }
}

}  // namespace vdc::canopen
