// vdc-master's I/O edge: the one place that sleeps, reads the clock, sends and receives, goes
// real-time, runs the logger thread and writes the files. Every decision is MasterNode's.
#pragma once
#include "vdcbus/drivers/transport.hpp"
#include "vdcbus/master/log_writer.hpp"
#include "vdcbus/master/master_node.hpp"

namespace vdc::master {

// The run's summary: the logger's statistics, the node's outcome and master-side counters,
// and the frames the kernel dropped before the master could read them.
RunSummary summarize(const MasterNode& node, const MasterOptions& o, LogWriter* log, const drv::Counters& transport);

// The whole run on `transport`: start-up, enable, the control loop for the duration, the
// stop, the summary. Returns the exit code (0; 1 runtime failure, arm stopped; 2 bad
// configuration) and prints the reason of a failure on stderr.
int run_master(const MasterOptions& o, drv::Transport& transport, const drv::Address& group);

}  // namespace vdc::master
