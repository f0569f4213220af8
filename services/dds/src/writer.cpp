// SPDX-License-Identifier: Apache-2.0
// Writer<T>: a DataWriter of a topic's profile, with its write failures counted.
#include <spdlog/spdlog.h>

#include "dds_internal.hpp"

namespace cfguard::dds {

using namespace detail;

template <class T>
struct Writer<T>::Impl : fdds::DataWriterListener {
    fdds::Publisher* publisher = nullptr;
    fdds::DataWriter* writer = nullptr;
    Counters* counters = nullptr;
    std::string topic;
    std::string service;

    void on_offered_incompatible_qos(fdds::DataWriter*,
                                     const fdds::OfferedIncompatibleQosStatus& s) override {
        ++counters->incompatible_qos;
        spdlog::error(
            "{}: a reader of {} wants QoS this writer does not offer (policy id {}): "
            "it gets nothing",
            service, topic, s.last_policy_id);
    }
    void on_liveliness_lost(fdds::DataWriter*, const fdds::LivelinessLostStatus&) override {
        ++counters->liveliness_lost;
        spdlog::warn("{}: liveliness lease of {} missed", service, topic);
    }
    void on_offered_deadline_missed(fdds::DataWriter*,
                                    const fdds::OfferedDeadlineMissedStatus&) override {
        ++counters->deadline_missed;
    }
};

template <class T>
Writer<T>::Writer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

template <class T>
Writer<T>::~Writer() {
    if (impl_ && impl_->writer != nullptr) {
        impl_->writer->set_listener(nullptr);
        impl_->publisher->delete_datawriter(impl_->writer);
    }
}

template <class T>
bool Writer<T>::write(const T& sample) {
    if (!impl_->writer->write(const_cast<T*>(&sample))) {
        ++impl_->counters->write_failures;
        return false;
    }
    return true;
}

template <class T>
bool Writer<T>::assert_liveliness() {
    return impl_->writer->assert_liveliness() == ReturnCode_t::RETCODE_OK;
}

template <class T>
int Writer<T>::matched() const {
    fdds::PublicationMatchedStatus s;
    impl_->writer->get_publication_matched_status(s);
    return s.current_count;
}

template <class T>
std::variant<std::unique_ptr<Writer<T>>, std::string> Participant::writer(
    const std::string& topic, const std::string& profile) {
    auto t = impl_->topic_for<T>(topic);
    if (auto* e = std::get_if<std::string>(&t)) {
        return *e;
    }
    auto w = std::make_unique<typename Writer<T>::Impl>();
    w->publisher = impl_->publisher;
    w->counters = &impl_->counters;
    w->topic = topic;
    w->service = impl_->name;
    fdds::DataWriterQos q;
    if (impl_->publisher->get_datawriter_qos_from_profile(profile, q) != ReturnCode_t::RETCODE_OK) {
        return "no data-writer profile '" + profile + "' in " + impl_->qos_file;
    }
    w->writer = impl_->publisher->create_datawriter(std::get<fdds::Topic*>(t), q, w.get(),
                                                    fdds::StatusMask::all());
    if (w->writer == nullptr) {
        return "cannot create a writer on " + topic + " with profile " + profile;
    }
    return std::unique_ptr<Writer<T>>(new Writer<T>(std::move(w)));
}

#define CFGUARD_INSTANTIATE(T)                                          \
    template class Writer<msg::T>;                                      \
    template std::variant<std::unique_ptr<Writer<msg::T>>, std::string> \
    Participant::writer<msg::T>(const std::string&, const std::string&);
CFGUARD_TOPIC_TYPES(CFGUARD_INSTANTIATE)
#undef CFGUARD_INSTANTIATE

}  // namespace cfguard::dds
