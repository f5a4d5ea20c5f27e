// Test captures written with libpcap itself (pcap_open_dead + pcap_dump, nanosecond
// timestamps): one record per element of `records`, stamped `ts_ns`, whose bytes (the link
// layer's header and payload) `bytes_of` gives.
#pragma once
#include <pcap/pcap.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace vdc::dumptest {

template <class Record, class BytesOf>
void write_pcap_records(const std::string& path, int dlt, const std::vector<Record>& records, BytesOf bytes_of) {
    pcap_t* dead = pcap_open_dead_with_tstamp_precision(dlt, 65535, PCAP_TSTAMP_PRECISION_NANO);
    if (!dead) throw std::runtime_error("pcap_open_dead failed");
    pcap_dumper_t* d = pcap_dump_open(dead, path.c_str());
    if (!d) {
        pcap_close(dead);
        throw std::runtime_error("pcap_dump_open " + path);
    }
    for (const Record& r : records) {
        const std::vector<std::uint8_t> bytes = bytes_of(r);
        pcap_pkthdr h{};
        h.ts.tv_sec = static_cast<time_t>(r.ts_ns / 1'000'000'000);
        h.ts.tv_usec = static_cast<suseconds_t>(r.ts_ns % 1'000'000'000);  // ns: the dumper's precision
        h.caplen = h.len = static_cast<bpf_u_int32>(bytes.size());
        pcap_dump(reinterpret_cast<u_char*>(d), &h, bytes.data());
    }
    pcap_dump_close(d);
    pcap_close(dead);
}

}  // namespace vdc::dumptest
