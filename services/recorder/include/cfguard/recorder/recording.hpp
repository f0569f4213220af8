// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <variant>
#include <vector>

struct sqlite3;

namespace cfguard::recorder {

/// One DDS sample as a recording keeps it: the topic, the vehicle (empty for samples that
/// belong to none, such as heartbeats), the sample's own vehicle time when it has one, the
/// host time it arrived, the writer's timestamp and the wire (CDR) bytes. Schema:
/// docs/recording.md.
struct RecordedSample {
    std::string topic;
    std::string vehicle;
    std::optional<std::int64_t> t_us;
    std::int64_t received_ns = 0;
    std::int64_t source_ns = 0;
    std::vector<std::uint8_t> cdr;
};

/// Format of the recording files this code writes and reads.
inline constexpr const char* kFormat = "cfguard-recording";
inline constexpr int kFormatVersion = 2;  // 2: State carries thrust

struct WriterOptions {
    int flush_ms = 200;               // a transaction at least this often (at most 1000)
    std::size_t max_queue = 1000000;  // samples waiting for the disk; beyond, new ones are dropped
};

struct WriterStats {
    std::uint64_t written = 0;
    std::uint64_t transactions = 0;
    std::uint64_t dropped = 0;  // the queue was full
    std::uint64_t failed = 0;   // a write the database refused
    std::string last_error;
};

/// Writes a recording: one SQLite file in WAL mode; samples are queued by any thread and
/// written by the writer's own thread in one transaction per flush interval, so that a killed
/// recorder loses at most the samples of the last interval and leaves a file that opens
/// cleanly. Thread safe.
class RecordingWriter {
public:
    /// Creates `path` (which must not exist: a recording is never overwritten) with the schema
    /// and the `meta` entries. Returns the reason on failure.
    static std::variant<std::unique_ptr<RecordingWriter>, std::string> create(
        const std::string& path, const std::map<std::string, std::string>& meta,
        const WriterOptions& options = {});
    ~RecordingWriter();
    RecordingWriter(const RecordingWriter&) = delete;
    RecordingWriter& operator=(const RecordingWriter&) = delete;

    void push(RecordedSample sample);
    /// Writes what is queued, stops the thread and closes the file.
    void close();
    [[nodiscard]] WriterStats stats() const;

private:
    RecordingWriter(sqlite3* db, const WriterOptions& options);
    void run();
    bool write_batch(std::deque<RecordedSample>& batch);
    std::int64_t topic_id(const std::string& topic);

    sqlite3* db_;
    WriterOptions options_;
    mutable std::mutex mutex_;
    std::condition_variable wake_;
    std::deque<RecordedSample> queue_;
    bool closing_ = false;
    WriterStats stats_;
    std::map<std::string, std::int64_t> topic_ids_;  // writer thread only
    std::thread thread_;
};

/// Reads a recording, in the order the samples were written.
class RecordingReader {
public:
    static std::variant<std::unique_ptr<RecordingReader>, std::string> open(
        const std::string& path);
    ~RecordingReader();
    RecordingReader(const RecordingReader&) = delete;
    RecordingReader& operator=(const RecordingReader&) = delete;

    [[nodiscard]] const std::map<std::string, std::string>& meta() const { return meta_; }
    /// Every sample (of `vehicle` and of none, when given) in recording order; `f` returns
    /// false to stop. Returns the reason when the file cannot be read to its end.
    std::optional<std::string> for_each(const std::function<bool(const RecordedSample&)>& f,
                                        const std::string& vehicle = {}) const;
    /// Samples per topic name.
    [[nodiscard]] std::map<std::string, std::uint64_t> counts() const;

private:
    explicit RecordingReader(sqlite3* db);
    sqlite3* db_;
    std::map<std::string, std::string> meta_;
};

}  // namespace cfguard::recorder
