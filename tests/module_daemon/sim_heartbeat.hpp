// Plays the virtual arm's heartbeat on a segment a test owns in place of vdc-sim-arm:
// SimulatedJoint reports a communication fault once the heartbeat is older than
// sim::heartbeat_stale_ns (1 s), and a loaded CI machine can take that long between creating
// the segment and enabling a module. Beats every 10 ms until destroyed.
#pragma once
#include <atomic>
#include <chrono>
#include <thread>

#include "vdcbus/drivers/shared_segment.hpp"
#include "vdcbus/rt/clock.hpp"

namespace vdc::test {

class SimHeartbeat {
public:
    explicit SimHeartbeat(drv::sim::SharedSegment& seg)
        : thread_([this, &seg] {
              while (beating_.load()) {
                  seg.segment().header.heartbeat_ns.store(vdc::rt::now_ns());
                  std::this_thread::sleep_for(std::chrono::milliseconds(10));
              }
          }) {}
    ~SimHeartbeat() {
        beating_.store(false);
        thread_.join();
    }
    SimHeartbeat(const SimHeartbeat&) = delete;
    SimHeartbeat& operator=(const SimHeartbeat&) = delete;

private:
    std::atomic<bool> beating_{true};
    std::thread thread_;
};

}  // namespace vdc::test
