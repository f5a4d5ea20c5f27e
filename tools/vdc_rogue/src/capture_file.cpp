#include "capture_file.hpp"

#include <pcap/pcap.h>

#include <stdexcept>

namespace vdc::rogue {

struct CaptureWriter::Handles {
    pcap_t* dead = nullptr;
    pcap_dumper_t* dump = nullptr;
    ~Handles() {
        if (dump) pcap_dump_close(dump);
        if (dead) pcap_close(dead);
    }
};

CaptureWriter::CaptureWriter(const std::string& path) : h_(std::make_unique<Handles>()) {
    h_->dead = pcap_open_dead_with_tstamp_precision(DLT_EN10MB, 65535, PCAP_TSTAMP_PRECISION_NANO);
    if (!h_->dead) throw std::runtime_error("pcap_open_dead failed");
    h_->dump = pcap_dump_open(h_->dead, path.c_str());
    if (!h_->dump) throw std::runtime_error("--record " + path + ": " + pcap_geterr(h_->dead));
}

CaptureWriter::~CaptureWriter() = default;

void CaptureWriter::write(std::span<const std::uint8_t> frame, std::int64_t realtime_ns) {
    pcap_pkthdr hdr{};
    hdr.ts.tv_sec = static_cast<time_t>(realtime_ns / 1'000'000'000);
    hdr.ts.tv_usec = static_cast<suseconds_t>(realtime_ns % 1'000'000'000);  // ns: the file's precision
    hdr.caplen = hdr.len = static_cast<bpf_u_int32>(frame.size());
    pcap_dump(reinterpret_cast<u_char*>(h_->dump), &hdr, frame.data());
    ++frames_;
}

void CaptureWriter::flush() { pcap_dump_flush(h_->dump); }

std::vector<std::vector<std::uint8_t>> read_capture(const std::string& path) {
    char err[PCAP_ERRBUF_SIZE] = {};
    pcap_t* p = pcap_open_offline_with_tstamp_precision(path.c_str(), PCAP_TSTAMP_PRECISION_NANO, err);
    if (!p) throw std::runtime_error("--replay " + path + ": " + err);
    if (const int dlt = pcap_datalink(p); dlt != DLT_EN10MB) {
        pcap_close(p);
        throw std::runtime_error("--replay " + path + ": not an Ethernet capture (link type " + std::to_string(dlt) +
                                 ")");
    }
    std::vector<std::vector<std::uint8_t>> frames;
    pcap_pkthdr* hdr = nullptr;
    const u_char* data = nullptr;
    while (pcap_next_ex(p, &hdr, &data) == 1) frames.emplace_back(data, data + hdr->caplen);
    pcap_close(p);
    return frames;
}

}  // namespace vdc::rogue
