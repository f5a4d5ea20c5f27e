-- vdcbus wire protocol v1 dissector for Wireshark / tshark (Lua 5.2, Wireshark >= 3.6).
-- Specification: docs/protocol.md. Registered on EtherType 0x88B5 (preference "ethertype") and,
-- for CAN and CAN FD (SocketCAN captures, candump logs), in the "can.id" table on the
-- protocol's identifiers function << 7 | node, functions 0-8 (0x000-0x47F; preference "can").
-- On CAN the segments (1-byte header: bit 7 LAST, bits 0-6 index) are reassembled per
-- identifier in capture order on the first pass, and the whole message is decoded, with the
-- same field tree as on Ethernet, on the packet of its LAST segment.
-- Every header and payload field is a ProtoField; compact16 fixed point is decoded to
-- physical values with the full scales in the preferences (defaults: docs/protocol.md 4.2,
-- vdc::proto::WireScales). The CRC-32C is recomputed here (table driven) and a mismatch is
-- expert info "vdcbus.crc.bad"; SATURATED bits are expert info "vdcbus.saturated".
-- A keyed tag (docs/protocol.md 3.6-3.7) is shown, not checked: AUTH_TAG, the key id, the tag
-- length, the sender's nonce (tag length 32), the tag and the key its role calls for. Checking
-- needs the bus key and the session's nonces: vdc-dump --auth-key.
--
-- Load:  tshark -X lua_script:tools/wireshark/vdcbus.lua -r FILE
--        or copy into ~/.local/lib/wireshark/plugins/ (see tools/wireshark/README.md).

local vdc = Proto("vdcbus", "vdcbus VDC control bus")

---------------------------------------------------------------------------------------------
-- CRC-32C (Castagnoli): reflected polynomial 0x82F63B78, init and final XOR 0xFFFFFFFF.
local crc_table = {}
for i = 0, 255 do
    local c = i
    for _ = 1, 8 do
        if bit32.band(c, 1) ~= 0 then
            c = bit32.bxor(bit32.rshift(c, 1), 0x82F63B78)
        else
            c = bit32.rshift(c, 1)
        end
    end
    crc_table[i] = c
end

local function crc32c(bytearray, len)
    local crc = 0xFFFFFFFF
    for i = 0, len - 1 do
        local b = bytearray:get_index(i)
        crc = bit32.bxor(crc_table[bit32.band(bit32.bxor(crc, b), 0xFF)], bit32.rshift(crc, 8))
    end
    return bit32.bxor(crc, 0xFFFFFFFF)
end

---------------------------------------------------------------------------------------------
-- Names.
local type_names = {
    [0x01] = "A_REQUEST", [0x02] = "A_REPLY", [0x03] = "B", [0x04] = "C_REPLY", [0x05] = "D",
    [0x10] = "DISCOVERY_REQUEST", [0x11] = "DISCOVERY_REPLY", [0x12] = "DESCRIPTOR_READ_REQUEST",
    [0x13] = "DESCRIPTOR_READ_REPLY", [0x14] = "CONFIGURE", [0x15] = "STATE_COMMAND",
    [0x16] = "STATUS_REPORT", [0x17] = "DIAGNOSTICS_REQUEST", [0x18] = "DIAGNOSTICS_REPLY",
}
local profile_names = { [0] = "compact16", [1] = "full32" }
local module_state_names = { [0] = "unconfigured", [1] = "configured", [2] = "enabled", [3] = "stopped", [4] = "fault" }
local command_names = { [1] = "enable", [2] = "disable", [3] = "stop", [4] = "reset" }
local reason_names = { [0] = "reply to CONFIGURE", [1] = "reply to STATE_COMMAND", [2] = "fault raised", [3] = "fault cleared" }
local result_names = { [0] = "accepted", [1] = "rejected (invalid value)", [2] = "rejected (not allowed in this state)" }

---------------------------------------------------------------------------------------------
-- Fields. Physical values are doubles; the unit is in the field name and the label.
local F = {}
local function f(key, field) F[key] = field end

f("version", ProtoField.uint8("vdcbus.version", "Version"))
f("type", ProtoField.uint8("vdcbus.type", "Type", base.HEX, type_names))
f("flags", ProtoField.uint8("vdcbus.flags", "Flags", base.HEX))
f("flag_tag", ProtoField.bool("vdcbus.flags.auth_tag", "AUTH_TAG", 8, nil, 0x01))
f("flag_key_id", ProtoField.uint8("vdcbus.flags.key_id", "Key id", base.DEC, nil, 0x0E))
f("address", ProtoField.uint8("vdcbus.address", "Address", base.DEC))
f("cycle", ProtoField.uint32("vdcbus.cycle", "Cycle", base.DEC))
f("session", ProtoField.uint16("vdcbus.session", "Session", base.HEX))
f("status", ProtoField.uint16("vdcbus.status", "Status", base.HEX))
f("st_state", ProtoField.uint16("vdcbus.status.state", "State", base.DEC, nil, 0x0007))
f("st_fault", ProtoField.bool("vdcbus.status.fault", "FAULT", 16, nil, 0x0008))
f("st_sat", ProtoField.bool("vdcbus.status.saturated", "SATURATED", 16, nil, 0x0010))
f("payload_length", ProtoField.uint16("vdcbus.payload_length", "Payload length", base.DEC))
f("profile", ProtoField.uint8("vdcbus.profile", "Profile", base.DEC, profile_names))
f("tag_length", ProtoField.uint8("vdcbus.tag_length", "Tag length", base.DEC))
f("auth", ProtoField.none("vdcbus.auth", "Authentication trailer"))
f("nonce", ProtoField.bytes("vdcbus.nonce", "Sender's session nonce"))
f("tag", ProtoField.bytes("vdcbus.tag", "Authentication tag (keyed BLAKE2b-128)"))
f("auth_role", ProtoField.string("vdcbus.auth.role", "Key that checks it"))
f("auth_checked", ProtoField.bool("vdcbus.auth.checked", "Tag checked"))
f("crc", ProtoField.uint32("vdcbus.crc", "CRC-32C", base.HEX))
f("crc_computed", ProtoField.uint32("vdcbus.crc.computed", "CRC-32C computed", base.HEX))
f("crc_ok", ProtoField.bool("vdcbus.crc_ok", "CRC OK"))
f("padding", ProtoField.bytes("vdcbus.padding", "Padding (Ethernet, or CAN FD length rounding)"))
-- CAN (docs/protocol.md 6)
f("can_seg", ProtoField.none("vdcbus.can.segment", "vdcbus CAN segment"))
f("can_seg_index", ProtoField.uint8("vdcbus.can.segment.index", "Segment index", base.DEC, nil, 0x7F))
f("can_seg_last", ProtoField.bool("vdcbus.can.segment.last", "LAST", 8, nil, 0x80))
f("can_seg_data", ProtoField.bytes("vdcbus.can.segment.data", "Segment data"))
f("can_reassembled_in", ProtoField.framenum("vdcbus.can.reassembled_in", "Message reassembled in frame"))
f("can_segments", ProtoField.uint8("vdcbus.can.segments", "Segments of this message"))
f("can_segment_frame", ProtoField.framenum("vdcbus.can.segment_frame", "Segment in frame"))
f("can_id", ProtoField.uint16("vdcbus.can.id", "CAN identifier", base.HEX))
f("can_function", ProtoField.uint8("vdcbus.can.function", "CAN function", base.DEC))
f("can_node", ProtoField.uint8("vdcbus.can.node", "CAN node", base.DEC))
f("can_expected_id", ProtoField.uint16("vdcbus.can.expected_id", "Identifier of this message's type and address", base.HEX))
f("can_identity_ok", ProtoField.bool("vdcbus.can.identity_ok", "Sent on its own identifier"))
-- cyclic
f("first", ProtoField.uint8("vdcbus.first", "First module"))
f("count", ProtoField.uint8("vdcbus.count", "Module count"))
f("pkg", ProtoField.none("vdcbus.pkg", "Package"))
f("pkg_address", ProtoField.uint8("vdcbus.pkg.address", "Package address"))
f("pkg_status", ProtoField.uint8("vdcbus.pkg.status", "Package status", base.HEX))
f("pkg_sat", ProtoField.bool("vdcbus.pkg.saturated", "SATURATED", 8, nil, 0x01))
f("pkg_fault", ProtoField.bool("vdcbus.pkg.fault", "FAULT", 8, nil, 0x02))
f("pkg_enabled", ProtoField.bool("vdcbus.pkg.enabled", "ENABLED", 8, nil, 0x04))
f("a_q", ProtoField.double("vdcbus.a.q", "q_k joint position (rad)"))
f("a_qdot", ProtoField.double("vdcbus.a.qdot", "qdot_k joint velocity (rad/s)"))
local axes = { "x", "y", "z" }
for _, ax in ipairs(axes) do
    f("b_v_" .. ax, ProtoField.double("vdcbus.b.v_" .. ax, "V linear " .. ax .. " (m/s)"))
    f("b_w_" .. ax, ProtoField.double("vdcbus.b.w_" .. ax, "V angular " .. ax .. " (rad/s)"))
    f("b_vr_" .. ax, ProtoField.double("vdcbus.b.vr_" .. ax, "V_r linear " .. ax .. " (m/s)"))
    f("b_wr_" .. ax, ProtoField.double("vdcbus.b.wr_" .. ax, "V_r angular " .. ax .. " (rad/s)"))
    f("b_g_" .. ax, ProtoField.double("vdcbus.b.g_" .. ax, "g_up " .. ax .. " (m/s^2)"))
    f("b_dvr_" .. ax, ProtoField.double("vdcbus.b.dvr_" .. ax, "dV_r/dt linear " .. ax .. " (m/s^2)"))
    f("b_dwr_" .. ax, ProtoField.double("vdcbus.b.dwr_" .. ax, "dV_r/dt angular " .. ax .. " (rad/s^2)"))
    f("c_f_" .. ax, ProtoField.double("vdcbus.c.f_" .. ax, "F_r force " .. ax .. " (N)"))
    f("c_m_" .. ax, ProtoField.double("vdcbus.c.m_" .. ax, "F_r moment " .. ax .. " (N*m)"))
end
f("b_qdot_r", ProtoField.double("vdcbus.b.qdot_r", "qdot_kr required joint velocity (rad/s)"))
f("b_qddot_r", ProtoField.double("vdcbus.b.qddot_r", "qddot_kr required joint acceleration (rad/s^2)"))
f("d_torque", ProtoField.double("vdcbus.d.torque", "D_k projection torque (N*m)"))
-- management
f("name", ProtoField.string("vdcbus.disc.name", "Name"))
f("serial", ProtoField.string("vdcbus.disc.serial", "Serial"))
f("fw_major", ProtoField.uint16("vdcbus.disc.fw_major", "Firmware major"))
f("fw_minor", ProtoField.uint16("vdcbus.disc.fw_minor", "Firmware minor"))
f("fw_patch", ProtoField.uint16("vdcbus.disc.fw_patch", "Firmware patch"))
f("desc_length", ProtoField.uint32("vdcbus.disc.descriptor_length", "Descriptor length (bytes)"))
f("desc_hash", ProtoField.bytes("vdcbus.disc.descriptor_hash", "Descriptor hash (BLAKE2b-256)"))
f("profiles", ProtoField.uint8("vdcbus.disc.profiles", "Profiles supported", base.HEX))
f("mstate", ProtoField.uint8("vdcbus.mgmt.state", "Module state", base.DEC, module_state_names))
f("offset", ProtoField.uint32("vdcbus.desc.offset", "Descriptor offset"))
f("length", ProtoField.uint16("vdcbus.desc.length", "Requested length"))
f("total_length", ProtoField.uint32("vdcbus.desc.total_length", "Descriptor total length"))
f("chunk_length", ProtoField.uint16("vdcbus.desc.chunk_length", "Chunk length"))
f("chunk", ProtoField.string("vdcbus.desc.chunk", "Chunk"))
f("cfg_address", ProtoField.uint8("vdcbus.cfg.address", "Address to take"))
f("cfg_profile", ProtoField.uint8("vdcbus.cfg.profile", "Profile", base.DEC, profile_names))
f("cfg_session", ProtoField.uint16("vdcbus.cfg.session", "Session", base.HEX))
f("cfg_rate", ProtoField.uint32("vdcbus.cfg.cycle_rate_hz", "Cycle rate (Hz)"))
local scale_names = { "position", "joint_velocity", "linear_velocity", "angular_velocity", "gravity", "force", "moment", "torque" }
local scale_units = { "rad", "rad/s", "m/s", "rad/s", "m/s^2", "N", "N*m", "N*m" }
for i, n in ipairs(scale_names) do
    f("cfg_" .. n, ProtoField.double("vdcbus.cfg.scale." .. n, "Full scale " .. n .. " (" .. scale_units[i] .. ")"))
end
f("command", ProtoField.uint8("vdcbus.cmd", "Command", base.DEC, command_names))
f("reason", ProtoField.uint8("vdcbus.report.reason", "Reason", base.DEC, reason_names))
f("result", ProtoField.uint8("vdcbus.report.result", "Result", base.DEC, result_names))
f("reserved", ProtoField.uint8("vdcbus.report.reserved", "Reserved"))
f("fault_bits", ProtoField.uint32("vdcbus.report.fault_bits", "Fault bits", base.HEX))
f("sat_count", ProtoField.uint32("vdcbus.report.saturation_count", "Saturation count"))
-- DIAGNOSTICS_REPLY (docs/protocol.md 5.6): counters in wire order.
local diag_counter_names = { "frames", "crc_errors", "decode_errors", "wrong_session", "stale_cycle",
    "foreign_source", "auth_refused", "a_replies", "torques_applied", "held_b", "d_too_old",
    "watchdog_trips", "limit_trips", "hardware_faults" }
f("diag_flags", ProtoField.uint8("vdcbus.diag.flags", "Flags", base.HEX))
f("diag_owned", ProtoField.bool("vdcbus.diag.owned", "Owned by a session", 8, nil, 0x01))
f("diag_confirmed", ProtoField.bool("vdcbus.diag.confirmed", "Session confirmed", 8, nil, 0x02))
f("diag_session", ProtoField.uint16("vdcbus.diag.session", "Session", base.HEX))
f("diag_owner", ProtoField.bytes("vdcbus.diag.owner", "Owner station"))
f("diag_watchdog", ProtoField.uint16("vdcbus.diag.watchdog_periods", "Watchdog periods"))
for _, n in ipairs(diag_counter_names) do f("diag_" .. n, ProtoField.uint32("vdcbus.diag." .. n, n)) end

local field_list = {}
for _, v in pairs(F) do field_list[#field_list + 1] = v end
vdc.fields = field_list

local ex_crc = ProtoExpert.new("vdcbus.crc.bad", "CRC-32C mismatch", expert.group.CHECKSUM, expert.severity.ERROR)
local ex_sat = ProtoExpert.new("vdcbus.saturated", "Value saturated at full scale", expert.group.PROTOCOL, expert.severity.WARN)
local ex_fault = ProtoExpert.new("vdcbus.fault", "FAULT flag set", expert.group.RESPONSE_CODE, expert.severity.WARN)
local ex_bad = ProtoExpert.new("vdcbus.malformed", "Malformed vdcbus message", expert.group.MALFORMED, expert.severity.ERROR)
local ex_seg = ProtoExpert.new("vdcbus.can.segment_error", "CAN segment error (message lost)", expert.group.SEQUENCE, expert.severity.ERROR)
local ex_identity = ProtoExpert.new("vdcbus.can.identity", "Message on another station's CAN identifier", expert.group.PROTOCOL, expert.severity.ERROR)
local ex_tag_length = ProtoExpert.new("vdcbus.tag.length", "Tag length neither 16 nor 32 (no keyed tag)", expert.group.PROTOCOL, expert.severity.WARN)
vdc.experts = { ex_crc, ex_sat, ex_fault, ex_bad, ex_seg, ex_identity, ex_tag_length }

---------------------------------------------------------------------------------------------
-- Preferences: the compact16 full scales (doubles, as text) and the EtherType.
local default_scales = {
    position = 4.0 * math.pi, joint_velocity = 8.0, linear_velocity = 4.0, angular_velocity = 8.0,
    gravity = 16.0, force = 400.0, moment = 100.0, torque = 100.0,
}
for i, n in ipairs(scale_names) do
    vdc.prefs["scale_" .. n] = Pref.string("Full scale " .. n .. " (" .. scale_units[i] .. ")",
        string.format("%.17g", default_scales[n]),
        "compact16 full scale S of " .. n .. " (robot file protocol: scales); code = round(v / S * max)")
end
vdc.prefs.ethertype = Pref.uint("EtherType", 0x88B5, "EtherType of the bus (ProtocolConfig::ethertype)")
vdc.prefs.can = Pref.bool("Dissect CAN identifiers 0x000-0x47F", true,
    "Decode 11-bit CAN frames with functions 0-8 (id = function << 7 | node) as vdcbus segments")

local function scale(n)
    local v = tonumber(vdc.prefs["scale_" .. n])
    if v == nil or v <= 0 then return default_scales[n] end
    return v
end

---------------------------------------------------------------------------------------------
-- Package layouts (docs/protocol.md 4.1): bytes including the 2-byte package header.
local package_bytes = {
    [0] = { A = 5, B = 34, C = 14, D = 4 },
    [1] = { A = 10, B = 94, C = 26, D = 6 },
}

-- Add one value: i16/i24 fixed point (compact16) or f32 (full32). Returns the new offset.
-- `unit` documents the call site; the field name carries it.
local function add_value(tree, field, buf, off, profile, scale_name, unit, bits24)
    local v, n
    if profile == 0 and scale_name ~= nil then
        n = bits24 and 3 or 2
        local code = buf(off, n):int()
        local maxc = bits24 and 8388607 or 32767
        v = code * scale(scale_name) / maxc
    else
        n = 4
        v = buf(off, 4):float()
    end
    tree:add(field, buf(off, n), v)  -- the unit is in the field name
    return off + n
end

local function dissect_package(tree, buf, off, x, profile, pinfo)
    local size = package_bytes[profile][x]
    local sub = tree:add(F.pkg, buf(off, size))
    local address = buf(off, 1):uint()
    local status = buf(off + 1, 1):uint()
    sub:add(F.pkg_address, buf(off, 1))
    local st = sub:add(F.pkg_status, buf(off + 1, 1))
    st:add(F.pkg_sat, buf(off + 1, 1))
    st:add(F.pkg_fault, buf(off + 1, 1))
    st:add(F.pkg_enabled, buf(off + 1, 1))
    sub:set_text(string.format("Package %s, module %d", x, address))
    if bit32.band(status, 0x01) ~= 0 then sub:add_proto_expert_info(ex_sat, "Module " .. address .. ": a value was clamped") end
    if bit32.band(status, 0x02) ~= 0 then sub:add_proto_expert_info(ex_fault, "Module " .. address .. " reports FAULT") end
    local o = off + 2
    if x == "A" then
        o = add_value(sub, F.a_q, buf, o, profile, "position", "rad", true)
        if profile == 1 then o = add_value(sub, F.a_qdot, buf, o, profile, nil, "rad/s") end
    elseif x == "B" then
        for _, ax in ipairs(axes) do o = add_value(sub, F["b_v_" .. ax], buf, o, profile, "linear_velocity", "m/s") end
        for _, ax in ipairs(axes) do o = add_value(sub, F["b_w_" .. ax], buf, o, profile, "angular_velocity", "rad/s") end
        for _, ax in ipairs(axes) do o = add_value(sub, F["b_vr_" .. ax], buf, o, profile, "linear_velocity", "m/s") end
        for _, ax in ipairs(axes) do o = add_value(sub, F["b_wr_" .. ax], buf, o, profile, "angular_velocity", "rad/s") end
        o = add_value(sub, F.b_qdot_r, buf, o, profile, "joint_velocity", "rad/s")
        for _, ax in ipairs(axes) do o = add_value(sub, F["b_g_" .. ax], buf, o, profile, "gravity", "m/s^2") end
        if profile == 1 then
            for _, ax in ipairs(axes) do o = add_value(sub, F["b_dvr_" .. ax], buf, o, profile, nil, "m/s^2") end
            for _, ax in ipairs(axes) do o = add_value(sub, F["b_dwr_" .. ax], buf, o, profile, nil, "rad/s^2") end
            o = add_value(sub, F.b_qddot_r, buf, o, profile, nil, "rad/s^2")
        end
    elseif x == "C" then
        for _, ax in ipairs(axes) do o = add_value(sub, F["c_f_" .. ax], buf, o, profile, "force", "N") end
        for _, ax in ipairs(axes) do o = add_value(sub, F["c_m_" .. ax], buf, o, profile, "moment", "N*m") end
    elseif x == "D" then
        o = add_value(sub, F.d_torque, buf, o, profile, "torque", "N*m")
    end
    return address
end

local exchange_of = { [0x01] = "A", [0x02] = "A", [0x03] = "B", [0x04] = "C", [0x05] = "D" }

-- Returns an error text or nil.
local function dissect_cyclic(tree, buf, p0, plen, mtype, profile, header_address, pinfo)
    local x = exchange_of[mtype]
    local pb = package_bytes[profile][x]
    if mtype == 0x02 or mtype == 0x04 then  -- one package
        if plen ~= pb then return string.format("payload length %d, %s package is %d bytes", plen, x, pb) end
        local a = dissect_package(tree, buf, p0, x, profile, pinfo)
        if a ~= header_address then return "package address differs from the header address" end
        return nil
    end
    if plen < 2 then return "payload shorter than first/count" end
    local first = buf(p0, 1):uint()
    local count = buf(p0 + 1, 1):uint()
    tree:add(F.first, buf(p0, 1))
    tree:add(F.count, buf(p0 + 1, 1))
    if first < 1 or count < 1 or first + count - 1 > 254 then return "first/count out of range" end
    if mtype == 0x01 then
        if plen ~= 2 then return "A_REQUEST payload must be 2 bytes" end
        return nil
    end
    if plen ~= 2 + count * pb then return string.format("payload length %d, expected 2 + %d x %d", plen, count, pb) end
    for j = 0, count - 1 do
        local a = dissect_package(tree, buf, p0 + 2 + j * pb, x, profile, pinfo)
        if a ~= first + j then return "package " .. j .. " has address " .. a .. ", expected " .. (first + j) end
    end
    return nil
end

local function dissect_management(tree, buf, p0, plen, mtype)
    local function need(n) if plen ~= n then return string.format("payload length %d, expected %d", plen, n) end end
    if mtype == 0x10 then return need(0) end
    if mtype == 0x11 then
        local e = need(92); if e then return e end
        tree:add(F.name, buf(p0, 32), buf(p0, 32):stringz())
        tree:add(F.serial, buf(p0 + 32, 16), buf(p0 + 32, 16):stringz())
        tree:add(F.fw_major, buf(p0 + 48, 2)); tree:add(F.fw_minor, buf(p0 + 50, 2)); tree:add(F.fw_patch, buf(p0 + 52, 2))
        tree:add(F.desc_length, buf(p0 + 54, 4))
        tree:add(F.desc_hash, buf(p0 + 58, 32))
        tree:add(F.profiles, buf(p0 + 90, 1))
        tree:add(F.mstate, buf(p0 + 91, 1))
    elseif mtype == 0x12 then
        local e = need(6); if e then return e end
        tree:add(F.offset, buf(p0, 4)); tree:add(F.length, buf(p0 + 4, 2))
    elseif mtype == 0x13 then
        if plen < 10 then return "DESCRIPTOR_READ_REPLY shorter than 10 bytes" end
        tree:add(F.offset, buf(p0, 4)); tree:add(F.total_length, buf(p0 + 4, 4))
        local l = buf(p0 + 8, 2):uint()
        tree:add(F.chunk_length, buf(p0 + 8, 2))
        if plen ~= 10 + l then return "chunk length disagrees with payload length" end
        if l > 0 then tree:add(F.chunk, buf(p0 + 10, l)) end
    elseif mtype == 0x14 then
        local e = need(72); if e then return e end
        tree:add(F.cfg_address, buf(p0, 1)); tree:add(F.cfg_profile, buf(p0 + 1, 1))
        tree:add(F.cfg_session, buf(p0 + 2, 2)); tree:add(F.cfg_rate, buf(p0 + 4, 4))
        for i, n in ipairs(scale_names) do
            tree:add(F["cfg_" .. n], buf(p0 + 8 + (i - 1) * 8, 8), buf(p0 + 8 + (i - 1) * 8, 8):float())
        end
    elseif mtype == 0x15 then
        local e = need(1); if e then return e end
        tree:add(F.command, buf(p0, 1))
    elseif mtype == 0x16 then
        local e = need(12); if e then return e end
        tree:add(F.mstate, buf(p0, 1)); tree:add(F.reason, buf(p0 + 1, 1)); tree:add(F.result, buf(p0 + 2, 1))
        tree:add(F.reserved, buf(p0 + 3, 1)); tree:add(F.fault_bits, buf(p0 + 4, 4)); tree:add(F.sat_count, buf(p0 + 8, 4))
    elseif mtype == 0x17 then
        return need(0)
    elseif mtype == 0x18 then
        local e = need(20 + 4 * #diag_counter_names); if e then return e end
        tree:add(F.mstate, buf(p0, 1))
        local fl = tree:add(F.diag_flags, buf(p0 + 1, 1))
        fl:add(F.diag_owned, buf(p0 + 1, 1)); fl:add(F.diag_confirmed, buf(p0 + 1, 1))
        tree:add(F.diag_session, buf(p0 + 2, 2)); tree:add(F.fault_bits, buf(p0 + 4, 4))
        tree:add(F.sat_count, buf(p0 + 8, 4)); tree:add(F.diag_owner, buf(p0 + 12, 6))
        tree:add(F.diag_watchdog, buf(p0 + 18, 2))
        for i, n in ipairs(diag_counter_names) do tree:add(F["diag_" .. n], buf(p0 + 20 + (i - 1) * 4, 4)) end
    end
    return nil
end

-- The CAN identifier a message goes out on (docs/protocol.md 6.2), or nil and why not.
local can_function_of = {
    [0x15] = 0, [0x16] = 1, [0x05] = 2, [0x03] = 3, [0x01] = 4, [0x02] = 5, [0x04] = 6,
    [0x10] = 7, [0x12] = 7, [0x14] = 7, [0x17] = 7, [0x11] = 8, [0x13] = 8, [0x18] = 8,
}
local function can_id_for_message(buf, mtype, address, plen)
    if (mtype == 0x03 or mtype == 0x05) and plen >= 2 then
        if buf(17, 1):uint() ~= 1 then return nil, "bad_module_count: a CAN B/D message carries one package" end
        address = buf(16, 1):uint()
    end
    local node
    if address == 0xFF then node = 0x7F
    elseif address <= 126 then node = address
    else return nil, "bad_address: address " .. address .. " has no CAN node" end
    return bit32.bor(bit32.lshift(can_function_of[mtype], 7), node), nil
end

-- The key a tagged message is checked with, from its header (proto::key_role): the bus key for
-- discovery, descriptor reads, CONFIGURE and any state command or report with a nonce; the
-- session's group key for what the master sends to all; the module's key for one module's traffic.
local function key_role(mtype, address, tlen)
    if mtype == 0x01 or mtype == 0x03 or mtype == 0x05 then return "group" end
    if mtype == 0x02 or mtype == 0x04 then return "module" end
    if mtype == 0x15 then
        if tlen == 32 then return "bus" end
        return address == 0xFF and "group" or "module"
    end
    if mtype == 0x16 then return tlen == 32 and "bus" or "module" end
    return "bus"
end

local role_text = {
    bus = "bus key",
    group = "group key (bus key, session, master's nonce)",
    module = "module key (bus key, session, both nonces)",
}

-- The trailer after the payload: nonce (tag length 32) and tag, described, not checked.
local function dissect_tag(tree, buf, off, tlen, mtype, address)
    local sub = tree:add(F.auth, buf(off, tlen))
    if tlen ~= 16 and tlen ~= 32 then
        sub:add(F.tag, buf(off, tlen))
        sub:add_proto_expert_info(ex_tag_length, string.format("tag length %d: a keyed tag is 16, or a nonce and 16", tlen))
        return
    end
    if tlen == 32 then sub:add(F.nonce, buf(off, 16)) end
    sub:add(F.tag, buf(off + tlen - 16, 16))
    local role = key_role(mtype, address, tlen)
    sub:add(F.auth_role, role):set_generated():set_text("Key that checks it: " .. role_text[role])
    sub:add(F.auth_checked, false):set_generated():append_text(" (unchecked: needs the bus key (vdc-dump --auth-key))")
    sub:append_text(string.format(", %s%s, unchecked", tlen == 32 and "nonce and tag" or "tag", ", " .. role .. " key"))
end

-- One whole vdc message (an Ethernet payload, or the segments of one CAN message joined).
-- `can`: nil on Ethernet, else { id = identifier, frames = { frame numbers of its segments } }.
local function dissect_message(buf, pinfo, root, can)
    local n = buf:len()
    pinfo.cols.protocol = "VDCBUS"
    local tree = root:add(vdc, buf())
    if can then
        tree:add(F.can_id, can.id):set_generated()
        tree:add(F.can_function, bit32.rshift(can.id, 7)):set_generated()
        tree:add(F.can_node, bit32.band(can.id, 0x7F)):set_generated()
        tree:add(F.can_segments, #can.frames):set_generated()
        for _, fn in ipairs(can.frames) do tree:add(F.can_segment_frame, fn):set_generated() end
    end
    if n < 16 then
        tree:add_proto_expert_info(ex_bad, "shorter than the 16-byte header (short_buffer)")
        pinfo.cols.info = "vdcbus: short frame"
        return n
    end
    local version = buf(0, 1):uint()
    local mtype = buf(1, 1):uint()
    local flags = buf(2, 1):uint()
    local address = buf(3, 1):uint()
    local cycle = buf(4, 4):uint()
    local status = buf(10, 2):uint()
    local plen = buf(12, 2):uint()
    local profile = buf(14, 1):uint()
    local tlen = buf(15, 1):uint()
    tree:add(F.version, buf(0, 1))
    tree:add(F.type, buf(1, 1))
    local fl = tree:add(F.flags, buf(2, 1))
    fl:add(F.flag_tag, buf(2, 1))
    fl:add(F.flag_key_id, buf(2, 1))
    tree:add(F.address, buf(3, 1))
    tree:add(F.cycle, buf(4, 4))
    tree:add(F.session, buf(8, 2))
    local st = tree:add(F.status, buf(10, 2))
    st:add(F.st_state, buf(10, 2))
    st:add(F.st_fault, buf(10, 2))
    st:add(F.st_sat, buf(10, 2))
    tree:add(F.payload_length, buf(12, 2))
    tree:add(F.profile, buf(14, 1))
    tree:add(F.tag_length, buf(15, 1))
    local tname = type_names[mtype] or string.format("UNKNOWN(0x%02x)", mtype)
    pinfo.cols.info = string.format("%s cycle %d addr %d", tname, cycle, address)
    tree:append_text(string.format(", %s, cycle %d, address %d", tname, cycle, address))
    if bit32.band(status, 0x0010) ~= 0 then st:add_proto_expert_info(ex_sat, "SATURATED: the sender clamped a value") end
    if bit32.band(status, 0x0008) ~= 0 then st:add_proto_expert_info(ex_fault, "FAULT bit set in header status") end

    local function malformed(why)
        tree:add_proto_expert_info(ex_bad, why)
        pinfo.cols.info:append(" [malformed: " .. why .. "]")
        return n
    end
    -- The order of checks is the reference decoder's (docs/protocol.md 7).
    if version ~= 1 then return malformed("bad_version") end
    if type_names[mtype] == nil then return malformed("unknown_type") end
    if profile > 1 then return malformed("bad_profile") end
    if (bit32.band(flags, 0x01) ~= 0) ~= (tlen ~= 0) then return malformed("bad_tag") end
    local total = 16 + plen + tlen + 4
    if n < total then return malformed(string.format("short_buffer: message needs %d bytes, frame has %d", total, n)) end
    if tlen > 0 then dissect_tag(tree, buf, 16 + plen, tlen, mtype, address) end
    local crc_sent = buf(total - 4, 4):uint()
    local crc_calc = crc32c(buf(0, total - 4):bytes(), total - 4)
    local crc_item = tree:add(F.crc, buf(total - 4, 4))
    tree:add(F.crc_computed, buf(total - 4, 4), crc_calc):set_generated()
    local ok = crc_sent == crc_calc
    tree:add(F.crc_ok, buf(total - 4, 4), ok):set_generated()
    if total < n then tree:add(F.padding, buf(total, n - total)) end
    if not ok then
        crc_item:add_proto_expert_info(ex_crc, string.format("CRC-32C 0x%08x, computed 0x%08x (bad_crc)", crc_sent, crc_calc))
        pinfo.cols.info:append(" [CRC ERROR]")
        return n  -- the payload is not trustworthy: not decoded, as the reference decoder does
    end
    tree:append_text(", " .. profile_names[profile])
    if can then
        -- The identifier is the sender's identity: a message whose own type and address give
        -- another one was sent by a station that is not who it claims (the receivers drop it).
        local want, why = can_id_for_message(buf, mtype, address, plen)
        local same = want ~= nil and want == can.id
        tree:add(F.can_identity_ok, same):set_generated()
        if want then tree:add(F.can_expected_id, want):set_generated() end
        if not same then
            local text = want and string.format("on 0x%03x, but its type and address belong on 0x%03x", can.id, want)
                or string.format("on 0x%03x: %s", can.id, why)
            tree:add_proto_expert_info(ex_identity, "identity mismatch " .. text)
            pinfo.cols.info:append(" [IDENTITY MISMATCH]")
        end
    end
    local err
    if exchange_of[mtype] then
        err = dissect_cyclic(tree, buf, 16, plen, mtype, profile, address, pinfo)
    else
        err = dissect_management(tree, buf, 16, plen, mtype)
    end
    if err then malformed(err) end
    return n
end

---------------------------------------------------------------------------------------------
-- CAN: reassembly per identifier, in capture order (docs/protocol.md 6.4). Wireshark hands
-- each frame's data here; the first pass (pinfo.visited false) joins the segments and keeps,
-- per frame number, what the segment was and, on a LAST segment, the whole message. Later
-- passes (and the GUI) only read that back.
local can_id_field = Field.new("can.id")
local kSlotBytes = 1024  -- the reassembler's slot (CanReassembler::kSlotBytes)
local partial = {}   -- identifier -> { bytes = ByteArray, next = index, frames = { numbers } }
local segments = {}  -- frame number -> { index, last, err, reassembled_in }
local messages = {}  -- frame number of a LAST segment -> { bytes = ByteArray, frames = { numbers } }

function vdc.init()
    partial, segments, messages = {}, {}, {}
end

local function dissect_can(buf, pinfo, root, id)
    local n = buf:len()
    if not pinfo.visited then
        local s = {}
        if n < 1 then
            s.err = "empty frame: no segment header"
        else
            local hdr = buf(0, 1):uint()
            s.index, s.last = bit32.band(hdr, 0x7F), bit32.band(hdr, 0x80) ~= 0
            local p = partial[id]
            if s.index == 0 then
                if p then
                    s.err = string.format("lost_last_segment: the message of frame %d (%d segments) on this identifier never got its last segment",
                        p.frames[1], #p.frames)
                end
                p = { bytes = ByteArray.new(), next = 0, frames = {} }
                partial[id] = p
            elseif p == nil then
                s.err = "segment_without_start: index " .. s.index .. " with no index 0 before it"
            elseif s.index ~= p.next then
                s.err = string.format("segment_out_of_order: index %d, expected %d (message of frame %d lost)", s.index, p.next, p.frames[1])
                partial[id] = nil
                p = nil
            end
            if p then
                if n > 1 then p.bytes:append(buf(1, n - 1):bytes()) end
                p.next = s.index + 1
                p.frames[#p.frames + 1] = pinfo.number
                if p.bytes:len() > kSlotBytes or p.next >= 128 then
                    s.err = "too_long: more than " .. kSlotBytes .. " bytes or 128 segments"
                    partial[id] = nil
                elseif s.last then
                    messages[pinfo.number] = p
                    for _, fn in ipairs(p.frames) do
                        if segments[fn] then segments[fn].reassembled_in = pinfo.number end
                    end
                    s.reassembled_in = pinfo.number
                    partial[id] = nil
                end
            end
        end
        segments[pinfo.number] = s
    end
    local s = segments[pinfo.number] or {}
    local st = root:add(F.can_seg, buf())
    st:set_text(string.format("vdcbus CAN segment, id 0x%03x (function %d, node %d)", id, bit32.rshift(id, 7), bit32.band(id, 0x7F)))
    if n >= 1 then
        st:add(F.can_seg_index, buf(0, 1))
        st:add(F.can_seg_last, buf(0, 1))
        if n > 1 then st:add(F.can_seg_data, buf(1, n - 1)) end
        st:append_text(string.format(", index %d%s", s.index or 0, s.last and ", LAST" or ""))
    end
    if s.reassembled_in then st:add(F.can_reassembled_in, s.reassembled_in):set_generated() end
    pinfo.cols.protocol = "VDCBUS"
    if s.err then
        st:add_proto_expert_info(ex_seg, s.err)
        pinfo.cols.info = string.format("vdcbus segment error on 0x%03x: %s", id, s.err)
    end
    local m = messages[pinfo.number]
    if m then
        local tvb = m.bytes:tvb("Reassembled vdc message")
        dissect_message(tvb, pinfo, root, { id = id, frames = m.frames })
    elseif not s.err then
        pinfo.cols.info = string.format("vdcbus segment %d on 0x%03x%s", s.index or 0, id,
            s.reassembled_in and (" (message in frame " .. s.reassembled_in .. ")") or "")
    end
    return n
end

function vdc.dissector(buf, pinfo, root)
    local cid = can_id_field()
    if cid then return dissect_can(buf, pinfo, root, cid.value) end
    return dissect_message(buf, pinfo, root, nil)
end

local registered_ethertype = nil
local registered_can = false
local function register()
    local t = DissectorTable.get("ethertype")
    if registered_ethertype ~= nil then t:remove(registered_ethertype, vdc) end
    registered_ethertype = vdc.prefs.ethertype
    t:add(registered_ethertype, vdc)
    -- 11-bit identifiers of functions 0-8 (STATE_COMMAND ... DISCOVERY/DESCRIPTOR replies).
    local ok, can = pcall(DissectorTable.get, "can.id")
    if ok and can then
        if vdc.prefs.can ~= registered_can then
            for id = 0, 8 * 128 + 127 do
                if vdc.prefs.can then can:add(id, vdc) else can:remove(id, vdc) end
            end
            registered_can = vdc.prefs.can
        end
    end
end
function vdc.prefs_changed() register() end
register()
