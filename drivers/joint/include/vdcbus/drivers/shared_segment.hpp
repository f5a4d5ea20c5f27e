// Mapping of the simulator's shared-memory segment (sim_segment.hpp) by name.
// create(): the simulator's side (owns the name, unlinks it on destruction).
// open():   a client's side (a module daemon, a test, `vdc-sim-arm --query`).
#pragma once
#include <string>

#include "vdcbus/drivers/sim_segment.hpp"

namespace vdc::drv::sim {

class SharedSegment {
public:
    // Creates /dev/shm/<name>. A stale segment whose simulator process is gone is replaced;
    // one whose simulator still runs is an error (std::runtime_error naming the pid).
    static SharedSegment create(const std::string& name, std::uint32_t n_modules, double period_s,
                                ClockMode clock);
    // Maps an existing segment; checks magic, version and size (std::runtime_error otherwise).
    static SharedSegment open(const std::string& name);

    SharedSegment(SharedSegment&& other) noexcept;
    SharedSegment& operator=(SharedSegment&& other) noexcept;
    SharedSegment(const SharedSegment&) = delete;
    SharedSegment& operator=(const SharedSegment&) = delete;
    ~SharedSegment();

    Segment& segment() noexcept { return *seg_; }
    const Segment& segment() const noexcept { return *seg_; }
    const std::string& name() const noexcept { return name_; }
    bool owner() const noexcept { return owner_; }

    // The name as shm_open wants it ("/name"); accepts "name" or "/name".
    static std::string normalized(const std::string& name);

private:
    SharedSegment(std::string name, Segment* seg, bool owner) : name_(std::move(name)), seg_(seg), owner_(owner) {}
    void release() noexcept;

    std::string name_;
    Segment* seg_ = nullptr;
    bool owner_ = false;
};

}  // namespace vdc::drv::sim
