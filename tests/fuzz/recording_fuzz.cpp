// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: what `cfguard export` (and `cfguard whatif`, through the same reader and
// decoding) makes of a recording. The first byte chooses the input's form:
//   even: samples of any topic with any CDR bytes, written into a well-formed recording by the
//         recorder's own writer; the export must read that file to its end (exit 0): a sample
//         whose CDR does not decode is skipped and counted, never the end of the export;
//   odd:  the rest of the input as the recording file itself (a damaged or foreign file); the
//         export reads it or refuses it with a reason (exit 1), nothing else.
// Both forms also run `cfguard export --info`.
#include <unistd.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "cfguard/dds/dds.hpp"
#include "cfguard/recorder/recording.hpp"
#include "export_command.hpp"

namespace {

namespace topic = cfguard::dds::topic;
constexpr std::array kTopics{topic::kState,      topic::kInnovation, topic::kImu,
                             topic::kDecks,      topic::kValues,     topic::kLink,
                             topic::kCapability, topic::kFault,      topic::kUnbalance,
                             topic::kOverride,   topic::kAck,        topic::kHeartbeat};
constexpr std::array kVehicles{"cf1", "cf2", ""};

const std::string& recording_path() {
    static const std::string path =
        "/tmp/cfguard-recording-fuzz-" + std::to_string(::getpid()) + ".db";
    return path;
}

void remove_recording() {
    for (const char* suffix : {"", "-wal", "-shm"}) {
        std::remove((recording_path() + suffix).c_str());
    }
}

int run_export(bool info) {
    cfguard::svc::ExportOptions o;
    o.recording = recording_path();
    o.info = info;
    std::ostringstream out;
    std::ostringstream err;
    const int rc = cfguard::svc::run_export(o, out, err);
    if (rc != 0 && err.str().empty()) {
        __builtin_trap();  // a refusal says why
    }
    return rc;
}

/// Samples as [topic][vehicle][length][CDR bytes ...], repeated while the input lasts.
bool write_samples(const std::uint8_t* data, std::size_t size) {
    auto created = cfguard::recorder::RecordingWriter::create(recording_path(), {{"lab", "fuzz"}});
    auto* writer = std::get_if<std::unique_ptr<cfguard::recorder::RecordingWriter>>(&created);
    if (writer == nullptr) {
        return false;
    }
    std::size_t i = 0;
    std::int64_t t_us = 0;
    while (i + 3 <= size) {
        cfguard::recorder::RecordedSample s;
        s.topic = kTopics[data[i] % kTopics.size()];
        s.vehicle = kVehicles[data[i + 1] % kVehicles.size()];
        if ((data[i + 1] & 0x80) != 0) {
            s.t_us = t_us;
        }
        t_us += 10000 * (data[i] >> 4);
        const std::size_t n = std::min<std::size_t>(data[i + 2], size - i - 3);
        s.cdr.assign(data + i + 3, data + i + 3 + n);
        (*writer)->push(std::move(s));
        i += 3 + n;
    }
    (*writer)->close();
    return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) {
        return 0;
    }
    remove_recording();
    if ((data[0] & 1) == 0) {
        if (!write_samples(data + 1, size - 1)) {
            __builtin_trap();  // a fresh file in /tmp must be creatable
        }
        if (run_export(false) != 0 || run_export(true) != 0) {
            __builtin_trap();  // a well-formed recording is read to its end
        }
    } else {
        std::ofstream(recording_path(), std::ios::binary)
            .write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
        run_export(false);
        run_export(true);
    }
    remove_recording();
    return 0;
}
