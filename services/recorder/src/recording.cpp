// SPDX-License-Identifier: Apache-2.0
#include "cfguard/recorder/recording.hpp"

#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <filesystem>

namespace cfguard::recorder {
namespace {

constexpr const char* kSchema = R"sql(
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE);
CREATE TABLE samples(
  id INTEGER PRIMARY KEY,
  topic INTEGER NOT NULL REFERENCES topics(id),
  vehicle TEXT NOT NULL,
  t_us INTEGER,
  received_ns INTEGER NOT NULL,
  source_ns INTEGER NOT NULL,
  cdr BLOB NOT NULL);
CREATE INDEX samples_by_vehicle ON samples(vehicle, id);
)sql";

std::string error_of(sqlite3* db) { return db != nullptr ? sqlite3_errmsg(db) : "out of memory"; }

bool exec(sqlite3* db, const char* sql, std::string& error) {
    char* message = nullptr;
    if (sqlite3_exec(db, sql, nullptr, nullptr, &message) != SQLITE_OK) {
        error = message != nullptr ? message : error_of(db);
        sqlite3_free(message);
        return false;
    }
    return true;
}

/// A prepared statement, finalized on scope exit.
class Statement {
public:
    Statement(sqlite3* db, const char* sql) {
        if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK) {
            stmt_ = nullptr;
        }
    }
    ~Statement() { sqlite3_finalize(stmt_); }
    Statement(const Statement&) = delete;
    Statement& operator=(const Statement&) = delete;
    [[nodiscard]] sqlite3_stmt* get() const { return stmt_; }
    explicit operator bool() const { return stmt_ != nullptr; }

private:
    sqlite3_stmt* stmt_ = nullptr;
};

std::string column_text(sqlite3_stmt* s, int i) {
    const auto* p = sqlite3_column_text(s, i);
    return p != nullptr ? std::string(reinterpret_cast<const char*>(p)) : std::string();
}

}  // namespace

// ---- writer ---------------------------------------------------------------------------------

std::variant<std::unique_ptr<RecordingWriter>, std::string> RecordingWriter::create(
    const std::string& path, const std::map<std::string, std::string>& meta,
    const WriterOptions& options) {
    std::error_code ec;
    if (std::filesystem::exists(path, ec)) {
        return path + " exists: a recording is never overwritten";
    }
    if (options.flush_ms < 1 || options.flush_ms > 1000) {
        return "the flush interval must be 1 to 1000 ms";
    }
    sqlite3* db = nullptr;
    if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) !=
        SQLITE_OK) {
        std::string e = "cannot create " + path + ": " + error_of(db);
        sqlite3_close(db);
        return e;
    }
    std::string error;
    // WAL with synchronous NORMAL: a committed transaction survives the process being killed
    // (not necessarily a power cut), and readers never block the writer.
    const bool ok = exec(db, "PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL;", error) &&
                    exec(db, kSchema, error);
    if (ok) {
        Statement insert(db, "INSERT INTO meta(key, value) VALUES(?, ?)");
        std::map<std::string, std::string> all = meta;
        all["format"] = kFormat;
        all["format_version"] = std::to_string(kFormatVersion);
        for (const auto& [key, value] : all) {
            sqlite3_reset(insert.get());
            sqlite3_bind_text(insert.get(), 1, key.c_str(), -1, SQLITE_TRANSIENT);
            sqlite3_bind_text(insert.get(), 2, value.c_str(), -1, SQLITE_TRANSIENT);
            if (!insert || sqlite3_step(insert.get()) != SQLITE_DONE) {
                error = error_of(db);
                break;
            }
        }
    }
    if (!ok || !error.empty()) {
        sqlite3_close(db);
        std::filesystem::remove(path, ec);
        return "cannot create " + path + ": " + error;
    }
    return std::unique_ptr<RecordingWriter>(new RecordingWriter(db, options));
}

RecordingWriter::RecordingWriter(sqlite3* db, const WriterOptions& options)
    : db_(db), options_(options), thread_([this] { run(); }) {}

RecordingWriter::~RecordingWriter() { close(); }

void RecordingWriter::push(RecordedSample sample) {
    const std::lock_guard lock(mutex_);
    if (closing_ || queue_.size() >= options_.max_queue) {
        ++stats_.dropped;
        return;
    }
    queue_.push_back(std::move(sample));
}

void RecordingWriter::close() {
    {
        const std::lock_guard lock(mutex_);
        if (closing_ && !thread_.joinable()) {
            return;
        }
        closing_ = true;
    }
    wake_.notify_all();
    if (thread_.joinable()) {
        thread_.join();
    }
    if (db_ != nullptr) {
        sqlite3_close(db_);  // checkpoints the WAL into the database file
        db_ = nullptr;
    }
}

WriterStats RecordingWriter::stats() const {
    const std::lock_guard lock(mutex_);
    return stats_;
}

void RecordingWriter::run() {
    const auto interval = std::chrono::milliseconds(options_.flush_ms);
    for (;;) {
        std::deque<RecordedSample> batch;
        bool last = false;
        {
            std::unique_lock lock(mutex_);
            wake_.wait_for(lock, interval, [this] { return closing_; });
            batch.swap(queue_);
            last = closing_;
        }
        if (!batch.empty()) {
            write_batch(batch);
        }
        if (last) {
            return;
        }
    }
}

std::int64_t RecordingWriter::topic_id(const std::string& topic) {
    if (const auto it = topic_ids_.find(topic); it != topic_ids_.end()) {
        return it->second;
    }
    Statement insert(db_, "INSERT OR IGNORE INTO topics(name) VALUES(?)");
    Statement select(db_, "SELECT id FROM topics WHERE name = ?");
    std::int64_t id = -1;
    if (insert && select) {
        sqlite3_bind_text(insert.get(), 1, topic.c_str(), -1, SQLITE_TRANSIENT);
        sqlite3_step(insert.get());
        sqlite3_bind_text(select.get(), 1, topic.c_str(), -1, SQLITE_TRANSIENT);
        if (sqlite3_step(select.get()) == SQLITE_ROW) {
            id = sqlite3_column_int64(select.get(), 0);
            topic_ids_[topic] = id;
        }
    }
    return id;
}

bool RecordingWriter::write_batch(std::deque<RecordedSample>& batch) {
    std::string error;
    std::uint64_t written = 0;
    std::uint64_t failed = 0;
    if (!exec(db_, "BEGIN", error)) {
        const std::lock_guard lock(mutex_);
        stats_.failed += batch.size();
        stats_.last_error = error;
        return false;
    }
    {
        Statement insert(db_,
                         "INSERT INTO samples(topic, vehicle, t_us, received_ns, source_ns, cdr) "
                         "VALUES(?, ?, ?, ?, ?, ?)");
        for (const RecordedSample& s : batch) {
            const std::int64_t topic = topic_id(s.topic);
            if (!insert || topic < 0) {
                ++failed;
                error = error_of(db_);
                continue;
            }
            sqlite3_stmt* st = insert.get();
            sqlite3_reset(st);
            sqlite3_bind_int64(st, 1, topic);
            sqlite3_bind_text(st, 2, s.vehicle.c_str(), static_cast<int>(s.vehicle.size()),
                              SQLITE_STATIC);
            if (s.t_us) {
                sqlite3_bind_int64(st, 3, *s.t_us);
            } else {
                sqlite3_bind_null(st, 3);
            }
            sqlite3_bind_int64(st, 4, s.received_ns);
            sqlite3_bind_int64(st, 5, s.source_ns);
            sqlite3_bind_blob(st, 6, s.cdr.data(), static_cast<int>(s.cdr.size()), SQLITE_STATIC);
            if (sqlite3_step(st) == SQLITE_DONE) {
                ++written;
            } else {
                ++failed;
                error = error_of(db_);
            }
        }
    }
    std::string commit_error;
    const bool committed = exec(db_, "COMMIT", commit_error);
    const std::lock_guard lock(mutex_);
    ++stats_.transactions;
    if (committed) {
        stats_.written += written;
        stats_.failed += failed;
    } else {
        std::string ignored;
        exec(db_, "ROLLBACK", ignored);
        stats_.failed += written + failed;
        error = commit_error;
    }
    if (!error.empty()) {
        stats_.last_error = error;
    }
    return committed && failed == 0;
}

// ---- reader ---------------------------------------------------------------------------------

std::variant<std::unique_ptr<RecordingReader>, std::string> RecordingReader::open(
    const std::string& path) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) {
        return "no recording at " + path;
    }
    sqlite3* db = nullptr;
    // Read-write so that SQLite can recover the WAL of a recorder that was killed; nothing is
    // written.
    if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
        sqlite3_close(db);
        db = nullptr;
        if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
            std::string e = "cannot open " + path + ": " + error_of(db);
            sqlite3_close(db);
            return e;
        }
    }
    auto reader = std::unique_ptr<RecordingReader>(new RecordingReader(db));
    Statement meta(db, "SELECT key, value FROM meta");
    if (!meta) {
        return path + " is not a cfguard recording: " + error_of(db);
    }
    while (sqlite3_step(meta.get()) == SQLITE_ROW) {
        reader->meta_[column_text(meta.get(), 0)] = column_text(meta.get(), 1);
    }
    const auto format = reader->meta_.find("format");
    if (format == reader->meta_.end() || format->second != kFormat) {
        return path + " is not a cfguard recording (no format entry in its meta table)";
    }
    const auto version = reader->meta_.find("format_version");
    if (version == reader->meta_.end() || version->second != std::to_string(kFormatVersion)) {
        return path + " has recording format version " +
               (version == reader->meta_.end() ? std::string("?") : version->second) +
               "; this cfguard reads version " + std::to_string(kFormatVersion);
    }
    return reader;
}

RecordingReader::RecordingReader(sqlite3* db) : db_(db) {}

RecordingReader::~RecordingReader() { sqlite3_close(db_); }

std::optional<std::string> RecordingReader::for_each(
    const std::function<bool(const RecordedSample&)>& f, const std::string& vehicle) const {
    const char* all =
        "SELECT t.name, s.vehicle, s.t_us, s.received_ns, s.source_ns, s.cdr FROM samples s "
        "JOIN topics t ON s.topic = t.id ORDER BY s.id";
    const char* one =
        "SELECT t.name, s.vehicle, s.t_us, s.received_ns, s.source_ns, s.cdr FROM samples s "
        "JOIN topics t ON s.topic = t.id WHERE s.vehicle = ? OR s.vehicle = '' ORDER BY s.id";
    Statement select(db_, vehicle.empty() ? all : one);
    if (!select) {
        return error_of(db_);
    }
    if (!vehicle.empty()) {
        sqlite3_bind_text(select.get(), 1, vehicle.c_str(), -1, SQLITE_TRANSIENT);
    }
    RecordedSample s;
    int rc = SQLITE_ROW;
    while ((rc = sqlite3_step(select.get())) == SQLITE_ROW) {
        sqlite3_stmt* st = select.get();
        s.topic = column_text(st, 0);
        s.vehicle = column_text(st, 1);
        s.t_us = sqlite3_column_type(st, 2) == SQLITE_NULL
                     ? std::nullopt
                     : std::optional<std::int64_t>(sqlite3_column_int64(st, 2));
        s.received_ns = sqlite3_column_int64(st, 3);
        s.source_ns = sqlite3_column_int64(st, 4);
        const auto* blob = static_cast<const std::uint8_t*>(sqlite3_column_blob(st, 5));
        const int size = sqlite3_column_bytes(st, 5);
        s.cdr.assign(blob, blob + std::max(size, 0));
        if (!f(s)) {
            return std::nullopt;
        }
    }
    if (rc != SQLITE_DONE) {
        return error_of(db_);
    }
    return std::nullopt;
}

std::map<std::string, std::uint64_t> RecordingReader::counts() const {
    std::map<std::string, std::uint64_t> out;
    Statement select(db_,
                     "SELECT t.name, COUNT(*) FROM samples s JOIN topics t ON s.topic = t.id "
                     "GROUP BY t.name");
    while (select && sqlite3_step(select.get()) == SQLITE_ROW) {
        out[column_text(select.get(), 0)] =
            static_cast<std::uint64_t>(sqlite3_column_int64(select.get(), 1));
    }
    return out;
}

}  // namespace cfguard::recorder
