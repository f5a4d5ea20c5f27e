// An object dictionary (CiA 301, 7.4): entries addressed by index and sub-index, each with a
// data type, an access right, a value and its default. The SDO server and the PDOs of a device
// read and write it; the device application keeps its process values in it (set/get).
//
// Built once (add ...), then never resized: reads and writes copy bytes into storage that
// already exists, so serving a frame allocates nothing.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string_view>
#include <vector>

#include "vdcbus/canopen/sdo_abort.hpp"

namespace vdc::canopen {

// CiA 301 data type indices (7.4.7.1).
enum class DataType : std::uint16_t {
    boolean = 0x01,
    int8 = 0x02,
    int16 = 0x03,
    int32 = 0x04,
    uint8 = 0x05,
    uint16 = 0x06,
    uint32 = 0x07,
    visible_string = 0x09,
    octet_string = 0x0A,
    domain = 0x0F,
};
// Bytes of a fixed-size type; 0 for strings and domains.
std::size_t fixed_size(DataType t) noexcept;
bool is_signed(DataType t) noexcept;

enum class Access : std::uint8_t { ro, wo, rw, constant };
constexpr bool readable(Access a) noexcept { return a != Access::wo; }
constexpr bool writable(Access a) noexcept { return a == Access::wo || a == Access::rw; }

inline constexpr std::size_t kMaxObjectBytes = 64;

struct ObjectEntry {
    std::uint16_t index = 0;
    std::uint8_t sub = 0;
    DataType type = DataType::uint8;
    Access access = Access::ro;
    bool pdo_mappable = false;
    std::uint8_t capacity = 0;  // bytes: the type's size, or the longest string accepted
    std::uint8_t size = 0;      // bytes of the current value
    std::uint8_t default_size = 0;
    std::array<std::uint8_t, kMaxObjectBytes> value{};
    std::array<std::uint8_t, kMaxObjectBytes> default_value{};
    const char* name = "";

    std::span<const std::uint8_t> bytes() const noexcept { return {value.data(), size}; }
    std::uint32_t key() const noexcept { return (static_cast<std::uint32_t>(index) << 8) | sub; }
};

class ObjectDictionary {
public:
    // Called before an SDO or PDO write is stored, with the new bytes (sizes already checked):
    // a non-zero abort code refuses the write. The device validates values and its state here.
    using WriteHook = std::function<AbortCode(const ObjectEntry&, std::span<const std::uint8_t>)>;

    // Integer and boolean entries (value = the default, truncated to the type's size).
    ObjectEntry& add(std::uint16_t index, std::uint8_t sub, DataType type, Access access, std::uint32_t value,
                     const char* name, bool pdo_mappable = false);
    // VISIBLE_STRING / OCTET_STRING / DOMAIN entries of at most `capacity` bytes.
    ObjectEntry& add_string(std::uint16_t index, std::uint8_t sub, Access access, std::string_view text,
                            std::size_t capacity, const char* name, DataType type = DataType::visible_string);

    const ObjectEntry* find(std::uint16_t index, std::uint8_t sub) const noexcept;
    ObjectEntry* find(std::uint16_t index, std::uint8_t sub) noexcept;
    bool has_index(std::uint16_t index) const noexcept;
    const std::vector<ObjectEntry>& entries() const noexcept { return entries_; }

    // SDO-side access with the checks of CiA 301: no_object / no_sub_index, read_write_only /
    // write_read_only, length_mismatch (fixed types: exactly their size) or length_too_high
    // (strings: at most the capacity), then the write hook.
    AbortCode check_read(std::uint16_t index, std::uint8_t sub) const noexcept;
    AbortCode write(std::uint16_t index, std::uint8_t sub, std::span<const std::uint8_t> data);
    // The write of a mapped RPDO entry: the same, without the access check of the SDO.
    AbortCode write_entry(ObjectEntry& e, std::span<const std::uint8_t> data);

    // Device-side access (no access check, no hook). get/get_signed of a missing object is 0.
    std::uint32_t get(std::uint16_t index, std::uint8_t sub) const noexcept;
    std::int32_t get_signed(std::uint16_t index, std::uint8_t sub) const noexcept;
    bool set(std::uint16_t index, std::uint8_t sub, std::uint32_t value) noexcept;
    // The value and the default it returns to at a reset (building a device's dictionary).
    bool set_default(std::uint16_t index, std::uint8_t sub, std::uint32_t value) noexcept;

    // Every entry with first <= index <= last back to its default (NMT reset node / reset
    // communication).
    void reset(std::uint16_t first, std::uint16_t last) noexcept;

    void set_write_hook(WriteHook hook) { hook_ = std::move(hook); }

private:
    ObjectEntry& insert(ObjectEntry e);

    std::vector<ObjectEntry> entries_;  // sorted by key()
    WriteHook hook_;
};

}  // namespace vdc::canopen
