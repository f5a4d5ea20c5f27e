// The run-unique naming scheme of vdc-hil. Everything a run creates carries the prefix
// "vdc<pid>" (pid of the vdc-hil process), so debris of a dead run can be recognised and
// removed without touching anything else:
//   namespaces  vdc<pid>-m (master), vdc<pid>-k<K> (module K, 1-based), vdc<pid>-r (--rogue)
//   root links  vdc<pid>hm, vdc<pid>h<K>, vdc<pid>hr   (the root-side veth ends, bridge ports)
//   in each ns  vdcbus0                     (the other veth end: the daemon's --interface)
//   impair      vdc<pid>im, vdc<pid>i<K>  (--impair: vdc-impair's end of the second veth pair)
//               vdc<pid>jm, vdc<pid>j<K>  (its peer, the bridge port in place of vdc<pid>hm / h<K>)
//   shm         /dev/shm/vdc<pid>-arm       (the virtual arm's segment)
//   vcan        vdc<pid>c<K>                (module K's CAN bus with --drives cia402; 13 chars at most)
//   vcan        vdc<pid>cb                  (the arm's bus with --bus can)
//   bridge      --bridge NAME (default vdcbr0), marked with the link alias "vdc-hil:<pid>"
#pragma once
#include <optional>
#include <string>
#include <sys/types.h>

namespace vdc::hil {

inline constexpr const char* bus_interface = "vdcbus0";

std::string run_prefix(pid_t pid);
std::string master_namespace(pid_t pid);
std::string module_namespace(pid_t pid, int k);
std::string master_host_link(pid_t pid);
std::string module_host_link(pid_t pid, int k);
std::string rogue_namespace(pid_t pid);
std::string rogue_host_link(pid_t pid);
std::string shm_name(pid_t pid);
// --impair: the forwarder's link and its bridge-port peer for module k (0: the master's link).
std::string impair_link(pid_t pid, int k);
std::string impair_bridge_port(pid_t pid, int k);
std::string drive_can_link(pid_t pid, int k);
std::string arm_can_link(pid_t pid);
std::string bridge_alias(pid_t pid);

// The creator pid of a name of this scheme (namespace, root link or shm), nullopt if the name
// is not one of ours. Exact match only: "vdc12-k3" → 12, "vdcbr0" → nullopt, "vdc12-k3x" → nullopt.
std::optional<pid_t> owner_of_name(const std::string& name);
// The creator pid from a bridge alias "vdc-hil:<pid>", nullopt otherwise.
std::optional<pid_t> owner_of_alias(const std::string& alias);

// True while a program that builds buses of this scheme runs with this pid (/proc/<pid>/comm is
// vdc-hil, bench_hil_floor or one of the hil test binaries); a reused pid of some other program
// counts as gone.
bool hil_process_alive(pid_t pid);

}  // namespace vdc::hil
