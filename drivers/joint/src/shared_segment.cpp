#include "vdcbus/drivers/shared_segment.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <new>
#include <stdexcept>

namespace vdc::drv::sim {
namespace {

std::runtime_error sys_error(const std::string& what, const std::string& name) {
    return std::runtime_error(what + " /dev/shm" + name + ": " + std::strerror(errno));
}

bool process_alive(std::uint32_t pid) {
    if (pid == 0) return false;
    return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM;
}

}  // namespace

std::string SharedSegment::normalized(const std::string& name) {
    if (name.empty() || name == "/") throw std::invalid_argument("shared-memory name is empty");
    std::string n = name.front() == '/' ? name : "/" + name;
    if (n.find('/', 1) != std::string::npos)
        throw std::invalid_argument("shared-memory name '" + name + "' must not contain '/' after the first character");
    if (n.size() > 200) throw std::invalid_argument("shared-memory name '" + name + "' is longer than 200 characters");
    return n;
}

SharedSegment SharedSegment::create(const std::string& name_in, std::uint32_t n_modules, double period_s,
                                    ClockMode clock) {
    const std::string name = normalized(name_in);
    if (n_modules == 0 || n_modules > max_modules)
        throw std::invalid_argument("module count " + std::to_string(n_modules) + " is outside 1.." +
                                    std::to_string(max_modules));
    if (!(period_s > 0.0)) throw std::invalid_argument("control period must be > 0 s");

    // A segment left by a dead simulator is debris: replace it. A live one is not ours.
    if (int fd = ::shm_open(name.c_str(), O_RDONLY, 0); fd >= 0) {
        struct stat st {};
        std::uint32_t pid = 0;
        if (::fstat(fd, &st) == 0 && static_cast<std::size_t>(st.st_size) >= sizeof(SegmentHeader)) {
            void* p = ::mmap(nullptr, sizeof(SegmentHeader), PROT_READ, MAP_SHARED, fd, 0);
            if (p != MAP_FAILED) {
                const auto* h = static_cast<const SegmentHeader*>(p);
                if (h->magic.load() == segment_magic) pid = h->sim_pid;
                ::munmap(p, sizeof(SegmentHeader));
            }
        }
        ::close(fd);
        if (process_alive(pid))
            throw std::runtime_error("/dev/shm" + name + " belongs to a running vdc-sim-arm (pid " +
                                     std::to_string(pid) + "): stop it or choose another --shm name");
        ::shm_unlink(name.c_str());
    }

    const int fd = ::shm_open(name.c_str(), O_CREAT | O_EXCL | O_RDWR, 0666);
    if (fd < 0) throw sys_error("cannot create", name);
    ::fchmod(fd, 0666);  // daemons may run as other users; umask must not narrow it
    if (::ftruncate(fd, static_cast<off_t>(segment_bytes)) != 0) {
        auto e = sys_error("cannot size", name);
        ::close(fd);
        ::shm_unlink(name.c_str());
        throw e;
    }
    void* p = ::mmap(nullptr, segment_bytes, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    ::close(fd);
    if (p == MAP_FAILED) {
        auto e = sys_error("cannot map", name);
        ::shm_unlink(name.c_str());
        throw e;
    }
    auto* seg = new (p) Segment();  // ftruncate zero-fills; placement-new sets the defaults
    seg->header.version = segment_version;
    seg->header.n_modules = n_modules;
    seg->header.period_s = period_s;
    seg->header.clock = clock;
    seg->header.sim_pid = static_cast<std::uint32_t>(::getpid());
    seg->header.magic.store(segment_magic, std::memory_order_release);
    return SharedSegment(name, seg, true);
}

SharedSegment SharedSegment::open(const std::string& name_in) {
    const std::string name = normalized(name_in);
    const int fd = ::shm_open(name.c_str(), O_RDWR, 0);
    if (fd < 0) {
        if (errno == ENOENT)
            throw std::runtime_error("no simulator segment /dev/shm" + name + ": start vdc-sim-arm --shm " +
                                     name.substr(1) + " first");
        throw sys_error("cannot open", name);
    }
    struct stat st {};
    if (::fstat(fd, &st) != 0) {
        auto e = sys_error("cannot stat", name);
        ::close(fd);
        throw e;
    }
    const auto size = static_cast<std::size_t>(st.st_size);
    // Name the version first: magic and version sit at the same offsets in every layout, so a
    // daemon and an arm of different builds tell each other which version each speaks.
    if (size >= sizeof(std::uint64_t) + sizeof(std::uint32_t)) {
        void* p = ::mmap(nullptr, sizeof(std::uint64_t) + sizeof(std::uint32_t), PROT_READ, MAP_SHARED, fd, 0);
        if (p != MAP_FAILED) {
            const auto* h = static_cast<const SegmentHeader*>(p);
            const bool magic_ok = h->magic.load(std::memory_order_acquire) == segment_magic;
            const std::uint32_t version = h->version;
            ::munmap(p, sizeof(std::uint64_t) + sizeof(std::uint32_t));
            if (magic_ok && version != segment_version) {
                ::close(fd);
                throw std::runtime_error("/dev/shm" + name + " is a vdc-sim-arm segment of version " +
                                         std::to_string(version) + ", this program speaks version " +
                                         std::to_string(segment_version) +
                                         ": vdc-sim-arm and its clients come from different builds");
            }
        }
    }
    if (size != segment_bytes) {
        ::close(fd);
        throw std::runtime_error("/dev/shm" + name + " has " + std::to_string(size) + " bytes, expected " +
                                 std::to_string(segment_bytes) + ": not a vdc-sim-arm segment of version " +
                                 std::to_string(segment_version));
    }
    void* p = ::mmap(nullptr, segment_bytes, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    ::close(fd);
    if (p == MAP_FAILED) throw sys_error("cannot map", name);
    auto* seg = static_cast<Segment*>(p);
    if (seg->header.magic.load(std::memory_order_acquire) != segment_magic || seg->header.version != segment_version) {
        ::munmap(p, segment_bytes);
        throw std::runtime_error("/dev/shm" + name + " is not a vdc-sim-arm segment of version " +
                                 std::to_string(segment_version) + " (not yet published, or not vdc-sim-arm's)");
    }
    return SharedSegment(name, seg, false);
}

SharedSegment::SharedSegment(SharedSegment&& o) noexcept : name_(std::move(o.name_)), seg_(o.seg_), owner_(o.owner_) {
    o.seg_ = nullptr;
    o.owner_ = false;
}

SharedSegment& SharedSegment::operator=(SharedSegment&& o) noexcept {
    if (this != &o) {
        release();
        name_ = std::move(o.name_);
        seg_ = o.seg_;
        owner_ = o.owner_;
        o.seg_ = nullptr;
        o.owner_ = false;
    }
    return *this;
}

SharedSegment::~SharedSegment() { release(); }

void SharedSegment::release() noexcept {
    if (!seg_) return;
    if (owner_) {
        seg_->header.running.store(0, std::memory_order_release);
        announce_step(seg_->header);  // clients blocked in wait_step see running = 0 at once
        ::shm_unlink(name_.c_str());
    }
    ::munmap(seg_, segment_bytes);
    seg_ = nullptr;
}

}  // namespace vdc::drv::sim
