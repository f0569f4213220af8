// SPDX-License-Identifier: Apache-2.0
// Reader<T>: a DataReader of a topic's profile, its samples to a callback in the delivering
// thread, writer liveliness, and each vehicle's silence judged by Freshness.
#include <sched.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <optional>
#include <thread>

#include "cfguard/dds/freshness.hpp"
#include "dds_internal.hpp"

namespace cfguard::dds {

using namespace detail;

template <class T>
struct Reader<T>::Impl : fdds::DataReaderListener {
    fdds::Subscriber* subscriber = nullptr;
    fdds::DataReader* reader = nullptr;
    Counters* counters = nullptr;
    std::string topic;
    std::string service;
    Callback callback;
    LivelinessCallback on_liveliness;
    SilenceCallback on_silence;
    std::int64_t deadline_ms = 0;  // the profile's, 0 when infinite

    static constexpr bool kKeyed = requires(const T& s) { s.vehicle(); };

    // Silence on the arrival clock (freshness.hpp): samples arrive on a DDS thread, the check
    // runs on its own; Fast DDS 2.9's deadline callback is only counted (docs/dds.md).
    std::mutex freshness_mutex;
    std::optional<Freshness> freshness;
    std::condition_variable checker_cv;
    bool stopping = false;  // under freshness_mutex
    std::thread checker;

    void start_checker() {
        if constexpr (kKeyed) {
            if (deadline_ms == 0 || !on_silence) {
                return;
            }
            freshness.emplace(std::chrono::milliseconds(deadline_ms));
            // A tenth of the deadline: a silence is reported at most that late.
            const auto period =
                std::chrono::milliseconds(std::max<std::int64_t>(deadline_ms / 10, 10));
            checker = std::thread([this, period] {
                std::unique_lock lock(freshness_mutex);
                while (!checker_cv.wait_for(lock, period, [this] { return stopping; })) {
                    const auto silent = freshness->expired(std::chrono::steady_clock::now());
                    lock.unlock();
                    for (const auto& vehicle : silent) {
                        spdlog::warn("{}: {} silent on {}: nothing for {} ms", service, vehicle,
                                     topic, deadline_ms);
                        on_silence(vehicle, true);
                    }
                    lock.lock();
                }
            });
        }
    }
    void stop_checker() {
        {
            const std::lock_guard lock(freshness_mutex);
            stopping = true;
        }
        checker_cv.notify_all();
        if (checker.joinable()) {
            checker.join();
        }
    }

    struct Return {
        std::string vehicle;
        std::int64_t silent_ms;
    };
    /// Notes the sample's arrival; a vehicle back from a silence is returned, to be reported
    /// once its sample has been delivered.
    std::optional<Return> seen(const T& sample) {
        if constexpr (kKeyed) {
            const std::lock_guard lock(freshness_mutex);
            if (!freshness) {
                return std::nullopt;
            }
            std::string vehicle = sample.vehicle().c_str();
            if (auto was = freshness->seen(vehicle, std::chrono::steady_clock::now())) {
                return Return{std::move(vehicle), was->count()};
            }
            return std::nullopt;
        } else {
            return std::nullopt;
        }
    }

    void report_back(const Return& r) {
        spdlog::info("{}: {} back on {} after {} ms of silence", service, r.vehicle, topic,
                     r.silent_ms);
        if (on_silence) {
            on_silence(r.vehicle, false);
        }
    }

    void on_data_available(fdds::DataReader* r) override {
        T sample;
        fdds::SampleInfo info;
        while (r->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
            if (!info.valid_data) {
                continue;  // an instance state change: meaning travels in fields, not disposes
            }
            const auto returned = seen(sample);
            const auto ts = info.source_timestamp;
            callback(std::move(sample),
                     SampleMeta{handle_of(info.publication_handle),
                                static_cast<std::int64_t>(ts.seconds()) * 1000000000 +
                                    static_cast<std::int64_t>(ts.nanosec())});
            if (returned) {
                report_back(*returned);
            }
            sample = T{};
        }
    }
    void on_requested_incompatible_qos(fdds::DataReader*,
                                       const fdds::RequestedIncompatibleQosStatus& s) override {
        ++counters->incompatible_qos;
        spdlog::error(
            "{}: a writer of {} offers QoS this reader cannot accept (policy id {}): "
            "its samples never arrive",
            service, topic, s.last_policy_id);
    }
    void on_requested_deadline_missed(fdds::DataReader*,
                                      const fdds::RequestedDeadlineMissedStatus&) override {
        // Counted only: Fast DDS 2.9 reports its timer's owner instance, which is not always
        // the one that missed (docs/dds.md, "Silence"); Freshness decides.
        ++counters->deadline_missed;
    }
    void on_liveliness_changed(fdds::DataReader*, const fdds::LivelinessChangedStatus& s) override {
        ++counters->liveliness_changed;
        if (on_liveliness) {
            // Lost or gone: the alive count drops; back or new: it rises.
            on_liveliness({handle_of(s.last_publication_handle), s.alive_count_change > 0});
        }
    }
    void on_sample_lost(fdds::DataReader*, const fdds::SampleLostStatus& s) override {
        counters->samples_lost += static_cast<std::uint64_t>(s.total_count_change);
    }
};

template <class T>
Reader<T>::Reader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

template <class T>
Reader<T>::~Reader() {
    if (impl_) {
        impl_->stop_checker();  // before the callbacks it calls go
    }
    if (impl_ && impl_->reader != nullptr) {
        impl_->reader->set_listener(nullptr);
        impl_->subscriber->delete_datareader(impl_->reader);
    }
}

template <class T>
int Reader<T>::matched() const {
    fdds::SubscriptionMatchedStatus s;
    impl_->reader->get_subscription_matched_status(s);
    return s.current_count;
}

template <class T>
std::variant<std::unique_ptr<Reader<T>>, std::string> Participant::reader(
    const std::string& topic, const std::string& profile, typename Reader<T>::Callback cb,
    typename Reader<T>::LivelinessCallback on_liveliness,
    typename Reader<T>::SilenceCallback on_silence) {
    auto t = impl_->topic_for<T>(topic);
    if (auto* e = std::get_if<std::string>(&t)) {
        return *e;
    }
    auto r = std::make_unique<typename Reader<T>::Impl>();
    r->subscriber = impl_->subscriber;
    r->counters = &impl_->counters;
    r->topic = topic;
    r->service = impl_->name;
    r->callback = std::move(cb);
    r->on_liveliness = std::move(on_liveliness);
    r->on_silence = std::move(on_silence);
    fdds::DataReaderQos q;
    if (impl_->subscriber->get_datareader_qos_from_profile(profile, q) !=
        ReturnCode_t::RETCODE_OK) {
        return "no data-reader profile '" + profile + "' in " + impl_->qos_file;
    }
    if (const auto& d = q.deadline().period; d != fastrtps::c_TimeInfinite) {
        r->deadline_ms = static_cast<std::int64_t>(d.seconds) * 1000 + d.nanosec / 1000000;
    }
    r->start_checker();
    r->reader = impl_->subscriber->create_datareader(std::get<fdds::Topic*>(t), q, r.get(),
                                                     fdds::StatusMask::all());
    if (r->reader == nullptr) {
        r->stop_checker();
        return "cannot create a reader on " + topic + " with profile " + profile;
    }
    return std::unique_ptr<Reader<T>>(new Reader<T>(std::move(r)));
}

#define CFGUARD_INSTANTIATE(T)                                                                    \
    template class Reader<msg::T>;                                                                \
    template std::variant<std::unique_ptr<Reader<msg::T>>, std::string>                           \
    Participant::reader<msg::T>(const std::string&, const std::string&, Reader<msg::T>::Callback, \
                                Reader<msg::T>::LivelinessCallback,                               \
                                Reader<msg::T>::SilenceCallback);
CFGUARD_TOPIC_TYPES(CFGUARD_INSTANTIATE)
#undef CFGUARD_INSTANTIATE

}  // namespace cfguard::dds
