#include "can_selection.hpp"

#include <algorithm>
#include <map>

namespace vdc::replay {

std::vector<CanFrameChoice> choose_can_frames(std::span<const dump::CanRecord> log,
                                              const std::set<proto::MsgType>& types) {
    std::vector<CanFrameChoice> out(log.size());
    proto::CanReassembler reasm;
    std::map<std::uint32_t, std::vector<std::size_t>> pending;  // identifier -> its message's frames so far
    auto give_up = [&](std::vector<std::size_t>& frames) {
        for (const std::size_t k : frames) out[k].verdict = Verdict::incomplete;
        frames.clear();
    };
    for (std::size_t i = 0; i < log.size(); ++i) {
        const dump::CanRecord& r = log[i];
        if (!dump::is_vdc_identifier(r)) continue;  // not_vdc
        const std::uint32_t id = r.can_id & proto::kCanSffMask;
        std::vector<std::size_t>& mine = pending[id];
        if (r.len == 0) {  // no segment header: the reassembler refuses it and keeps the slot as it was
            out[i].verdict = Verdict::incomplete;
            continue;
        }
        // A new index 0 restarts the identifier's message: the unfinished one is lost.
        if ((r.data[0] & 0x7Fu) == 0) give_up(mine);
        proto::CanFrame f;
        f.id = id;
        f.flags = r.fd ? static_cast<std::uint8_t>(proto::kCanFlagFd |
                                                   ((r.fd_flags & dump::kCanFdBrs) ? proto::kCanFlagBrs : 0))
                       : 0;
        f.len = r.len;
        std::copy_n(r.data.begin(), r.len, f.data.begin());
        proto::CanReassembler::Result res = reasm.push(f);
        if (res.status == proto::CanReassembler::Status::error && res.error == proto::Error::no_slot) {
            // Every slot holds a message whose last segment never came: those are lost.
            for (auto& [other, frames] : pending) give_up(frames);
            reasm.abandon_all();
            res = reasm.push(f);
        }
        mine.push_back(i);
        if (res.status == proto::CanReassembler::Status::error) {
            give_up(mine);
            continue;
        }
        if (res.status == proto::CanReassembler::Status::incomplete) continue;
        const auto m = proto::decode_message(res.message);
        Verdict v = Verdict::corrupt;
        if (m.ok()) {
            const auto want = proto::can_id_for_message(m.value);
            if (want.ok() && want.value == id)
                v = types.empty() || types.count(m.value.header.type) ? Verdict::send : Verdict::type;
        }
        for (const std::size_t k : mine) {
            out[k].verdict = v;
            if (m.ok()) out[k].type = m.value.header.type;
        }
        mine.clear();
    }
    for (auto& [id, frames] : pending) give_up(frames);
    return out;
}

}  // namespace vdc::replay
