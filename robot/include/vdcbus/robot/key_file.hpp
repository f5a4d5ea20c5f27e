// The bus key file (docs/security.md, "Keys"): the 32-byte key every station of one bus shares
// and its id, as YAML:
//
//     key_id: 1                 # 0-7, carried in every tagged frame's header
//     key: 000102...1e1f        # 64 hex digits
//
// A key must not be readable by anyone else: the file must be a regular file owned by the
// user who reads it, with no permission for group or others (mode 0600 or 0400). Anything else
// is refused with a RobotFileError that says why and what to do.
#pragma once
#include <string>

#include "vdcbus/protocol/auth.hpp"

namespace vdc {

proto::AuthKey load_bus_key(const std::string& path);
// Write a fresh random key with `key_id` to `path` (created 0600; an existing file is refused).
void write_new_bus_key(const std::string& path, std::uint8_t key_id);
// A short public name of a key, to compare the keys of two stations without showing either:
// 16 hex digits of unkeyed BLAKE2b-64 over a label, the key id and the key.
std::string key_fingerprint(const proto::AuthKey& key);
// 16 random bytes from the operating system (libsodium's randombytes): the session nonce a
// master draws per run, the seed a module daemon makes its nonces from (docs/protocol.md §3.7).
proto::Nonce random_nonce();

}  // namespace vdc
