#include "summary.hpp"

#include "vdcbus/protocol/can.hpp"
#include "vdcbus/support/percentile.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace vdc::dump {

using proto::MsgType;

Percentiles percentiles(std::vector<double> v) {
    Percentiles p;
    p.n = v.size();
    if (v.empty()) return p;
    std::sort(v.begin(), v.end());
    p.p50 = support::percentile_of_sorted(v, 50);
    p.p99 = support::percentile_of_sorted(v, 99);
    p.max = v.back();
    p.min = v.front();
    p.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
    return p;
}

CycleTracker::Cycle& CycleTracker::cycle(std::uint32_t c) {
    auto it = index_.find(c);
    if (it != index_.end()) return cycles_[it->second];
    index_.emplace(c, cycles_.size());
    cycles_.push_back(Cycle{});
    cycles_.back().cycle = c;
    return cycles_.back();
}

void CycleTracker::note_newest(std::uint32_t c) {
    if (!have_newest_ || proto::cycle_newer(c, newest_)) {
        newest_ = c;
        stopped_in_newest_ = false;
    }
    have_newest_ = true;
}

bool CycleTracker::add_can(const DecodedFrame& f) {
    s_.can = true;
    CanStats& c = s_.can_stats;
    // Who sent on this identifier: the master for its functions, else the module of the node.
    auto attribute = [&](std::uint64_t ModuleStats::*m, std::uint64_t MasterStats::*ms) {
        if (proto::can_id_from_master(f.can.id)) ++(s_.master.*ms);
        else ++(s_.modules[proto::can_id_node(f.can.id)].*m);
    };
    switch (f.can.event) {
        case CanEvent::not_vdc:
            ++c.not_vdc_frames;
            ++s_.other_frames;
            return false;
        case CanEvent::segment_error:
            if (f.can.segment_error == SegmentError::unfinished_at_end) {
                ++c.unfinished_at_end;  // the capture, not the bus, cut it
                return false;
            }
            ++c.segment_errors;
            attribute(&ModuleStats::segment_errors, &MasterStats::segment_errors);
            switch (f.can.segment_error) {
                case SegmentError::out_of_order: ++c.out_of_order; break;
                case SegmentError::without_start: ++c.without_start; break;
                case SegmentError::lost_last_segment: ++c.lost_last_segment; break;
                case SegmentError::too_long: ++c.too_long; break;
                case SegmentError::no_slot: ++c.no_slot; break;
                case SegmentError::empty_frame: ++c.empty_frames; break;
                default: break;
            }
            if (f.can.message_lost) {
                ++c.messages_lost;
                attribute(&ModuleStats::messages_lost, &MasterStats::messages_lost);
            }
            return false;
        case CanEvent::message: break;
    }
    ++c.messages;
    c.segments += f.can.segments;
    if (f.can.segments > 1) ++c.multi_segment_messages;
    if (f.can.identity_checked && !f.can.identity_ok) {
        // Sent by another station than it claims: the CAN transport drops it, so the master
        // and the modules never use it.
        ++c.identity_mismatch;
        attribute(&ModuleStats::identity_mismatch, &MasterStats::identity_mismatch);
        ++s_.vdc_messages;
        return false;
    }
    return true;
}

void CycleTracker::add(const DecodedFrame& f) {
    if (f.link == Link::can && !add_can(f)) return;
    if (!f.is_vdc) {
        ++s_.other_frames;
        return;
    }
    ++s_.vdc_messages;
    if (!f.type_known) {
        ++s_.undecodable;
        return;
    }
    const MsgType t = f.header.type;
    const bool master = from_master(t);
    const bool cyclic_type = t == MsgType::a_request || t == MsgType::a_reply || t == MsgType::b ||
                             t == MsgType::c_reply || t == MsgType::d;
    if (!cyclic_type) ++s_.management_messages;
    if (!f.crc_ok) {
        // The header is unverified here; the address is what the (corrupt) frame says.
        std::uint64_t& slot = f.crc_checked ? (master ? s_.master.crc_errors : s_.modules[f.header.address].crc_errors)
                                            : (master ? s_.master.decode_errors : s_.modules[f.header.address].decode_errors);
        ++slot;
        return;
    }
    if (!cyclic_type) {
        // The master stopping the arm (stop/disable) ends the current cycle: what it still
        // expected there is lost, not cut off by the end of the capture.
        if (t == MsgType::state_command && f.error == proto::Error::ok && have_newest_) stopped_in_newest_ = true;
        return;
    }
    if (f.error != proto::Error::ok) {
        ++(master ? s_.master.decode_errors : s_.modules[f.header.address].decode_errors);
        return;
    }
    const std::uint32_t c = f.header.cycle;
    const std::int64_t ts = f.timestamp_ns;
    if (master) {
        if (t == MsgType::a_request) ++s_.master.a_requests;
        if (t == MsgType::b) ++s_.master.b_frames;
        if (t == MsgType::d) ++s_.master.d_frames;
        for (const Package& p : f.packages)
            if (p.status & proto::kPkgSaturated) ++s_.modules[p.address].saturated;
        if (stale(c)) {  // an older cycle's frame after a newer one: the modules discard it
            ++s_.master.out_of_order;
            return;
        }
        Cycle& cy = cycle(c);
        const std::uint32_t key = static_cast<std::uint32_t>(t) << 8 | f.first;
        if (cy.seen[key]++ > 0) {
            ++s_.master.duplicate;
            return;
        }
        if (t == MsgType::a_request) {
            cy.a_request_ns = ts;
            cy.first = f.first;
            cy.count = f.count;
            for (unsigned a = f.first; a < unsigned(f.first) + f.count; ++a) {
                ModuleSlot& sl = cy.slots[static_cast<std::uint8_t>(a)];
                sl.asked = true;
                s_.modules[static_cast<std::uint8_t>(a)];  // asked modules appear in the report
                if (sl.a_reply_ns >= 0) ++s_.modules[static_cast<std::uint8_t>(a)].out_of_order;  // reply before request
            }
        } else {
            for (const Package& p : f.packages) {
                ModuleSlot& sl = cy.slots[p.address];
                if (t == MsgType::b) {
                    if (sl.b_ns < 0) sl.b_ns = ts;
                    if (sl.c_reply_ns >= 0) ++s_.modules[p.address].out_of_order;  // C before its B
                } else if (sl.d_ns < 0) {
                    sl.d_ns = ts;
                }
            }
            // On CAN every module has its own B and D message: the phase ends at the last one.
            std::int64_t& last_ns = t == MsgType::b ? cy.last_b_ns : cy.last_d_ns;
            last_ns = std::max(last_ns, ts);
            std::int64_t& first_ns = t == MsgType::b ? cy.first_b_ns : cy.first_d_ns;
            if (first_ns < 0) first_ns = ts;
        }
        note_newest(c);
        return;
    }
    // Module replies: exactly one package, address checked by the decoder.
    const std::uint8_t a = f.packages.front().address;
    ModuleStats& m = s_.modules[a];
    if (f.packages.front().status & proto::kPkgSaturated) ++m.saturated;
    if (stale(c)) {  // arrived after the master had started a newer cycle: discarded as stale
        ++m.out_of_order;
        ++m.late;
        return;
    }
    Cycle& cy = cycle(c);
    const std::uint32_t key = static_cast<std::uint32_t>(t) << 8 | a;
    if (cy.seen[key]++ > 0) {
        ++m.duplicate;
        return;
    }
    // The master sends B only after its A deadline and D only after its C deadline: a reply
    // captured after that frame came too late to be used (the master counts it lost).
    // Nor is a reply after the master stopped the arm in this cycle.
    if ((t == MsgType::a_reply && (cy.last_b_ns >= 0 || cy.last_d_ns >= 0)) || (t == MsgType::c_reply && cy.last_d_ns >= 0) ||
        (stopped_in_newest_ && c == newest_)) {
        ++m.late;
        return;
    }
    ModuleSlot& sl = cy.slots[a];
    if (t == MsgType::a_reply) {
        sl.a_reply_ns = ts;
        ++m.a_replies;
    } else {
        sl.c_reply_ns = ts;
        ++m.c_replies;
    }
}

Summary CycleTracker::finish() {
    Summary s = s_;
    s.cycles = cycles_.size();
    s.a_deadline_us = dl_.a_us;
    s.c_deadline_us = dl_.c_us;
    s.margin_us = dl_.margin_us;
    for (Cycle& cy : cycles_) {
        CycleReport r;
        r.cycle = cy.cycle;
        r.has_a_request = cy.a_request_ns >= 0;
        // Latencies of every reply used in its cycle, and the replies near the master's deadline.
        for (const auto& [a, sl] : cy.slots) {
            ModuleStats& m = s.modules[a];
            if (sl.asked && r.has_a_request && sl.a_reply_ns >= 0 && sl.a_reply_ns >= cy.a_request_ns) {
                const double us = static_cast<double>(sl.a_reply_ns - cy.a_request_ns) / 1e3;
                r.a_latency_us[a] = us;
                m.a_latency_us.push_back(us);
            }
            if (sl.b_ns >= 0 && sl.c_reply_ns >= sl.b_ns) {
                const double us = static_cast<double>(sl.c_reply_ns - sl.b_ns) / 1e3;
                r.c_latency_us[a] = us;
                m.c_latency_us.push_back(us);
            }
            if (!r.has_a_request) continue;
            // The master closes a phase when all replies are in or at its deadline. A next-phase
            // frame captured later than A request + deadline − margin means the phase may have
            // ended by the deadline: a reply captured before that frame may still have been too
            // late for the master (it crossed the bridge after the deadline). Counted, not judged.
            auto near = [&](std::int64_t reply_ns, std::int64_t next_ns, double deadline_us) {
                if (deadline_us <= 0 || reply_ns < 0 || next_ns < reply_ns) return;
                if (static_cast<double>(next_ns - cy.a_request_ns) / 1e3 > deadline_us - dl_.margin_us) ++m.near_deadline;
            };
            near(sl.a_reply_ns, cy.first_b_ns, dl_.a_us);
            near(sl.c_reply_ns, cy.first_d_ns, dl_.c_us);
        }
        bool complete = r.has_a_request && cy.count > 0;
        bool all_d = true;
        for (const auto& [a, sl] : cy.slots) {
            if (sl.asked) {
                complete = complete && sl.a_reply_ns >= 0 && sl.b_ns >= 0 && sl.c_reply_ns >= 0 && sl.d_ns >= 0;
                all_d = all_d && sl.d_ns >= 0;
            }
        }
        r.complete = complete;
        // The newest cycle without all its D packages may simply have been cut by the end of
        // the capture: nothing in it is counted lost or missing.
        const bool newest_open = have_newest_ && cy.cycle == newest_ && !(r.has_a_request && all_d);
        r.stopped_by_master = newest_open && stopped_in_newest_;
        r.cut_by_capture_end = newest_open && !stopped_in_newest_;
        for (const auto& [a, sl] : cy.slots) {
            ModuleStats& m = s.modules[a];
            if (!sl.asked || r.cut_by_capture_end) continue;
            if (sl.a_reply_ns < 0) {
                ++m.lost_a;
                r.lost_a.push_back(a);
            }
            if (sl.b_ns < 0) ++s.master.missing_b;
            else if (sl.c_reply_ns < 0) {
                ++m.lost_c;
                r.lost_c.push_back(a);
            }
            if (sl.d_ns < 0) ++s.master.missing_d;
        }
        if (r.has_a_request && cy.last_d_ns >= cy.a_request_ns) {
            r.comm_us = static_cast<double>(cy.last_d_ns - cy.a_request_ns) / 1e3;
            s.comm_us.push_back(r.comm_us);
        }
        (complete ? s.complete_cycles : s.incomplete_cycles) += 1;
        s.per_cycle.push_back(std::move(r));
    }
    return s;
}

}  // namespace vdc::dump
