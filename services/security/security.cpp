// SPDX-License-Identifier: Apache-2.0
#include "security.hpp"

#include <openssl/bio.h>
#include <openssl/ec.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>
#include <sys/stat.h>

#include <algorithm>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <random>
#include <sstream>
#include <tuple>

namespace cfguard::security {

namespace fs = std::filesystem;

namespace {

// The documents cover every domain: a lab picks its domain in the lab file, not here.
constexpr std::string_view kDomains =
    "<domains><id_range><min>0</min><max>232</max></id_range></domains>";

// Every cfguard topic's payload is encrypted: overrides, faults and telemetry for what they
// command and show, and the health topics and heartbeats because they name the vehicles too.
// Anything else on the domain is signed, so that nothing unauthenticated is believed on it.
constexpr std::array<std::string_view, 1> kEncrypted{"cfguard/*"};

const Role& role_named(std::string_view name) {
    for (const Role& r : kRoles) {
        if (r.name == name) {
            return r;
        }
    }
    return kRoles.back();  // tools: reads only
}

std::string iso8601(std::int64_t t_s) {
    const std::time_t t = static_cast<std::time_t>(t_s);
    std::tm tm{};
    ::gmtime_r(&t, &tm);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
    return buf;
}

std::string openssl_error() {
    const unsigned long e = ERR_get_error();
    if (e == 0) {
        return "unknown OpenSSL error";
    }
    char buf[256];
    ERR_error_string_n(e, buf, sizeof buf);
    return buf;
}

struct BioFree {
    void operator()(BIO* b) const { BIO_free(b); }
};
struct KeyFree {
    void operator()(EVP_PKEY* k) const { EVP_PKEY_free(k); }
};
struct CertFree {
    void operator()(X509* x) const { X509_free(x); }
};
struct Pkcs7Free {
    void operator()(PKCS7* p) const { PKCS7_free(p); }
};
using Bio = std::unique_ptr<BIO, BioFree>;
using Key = std::unique_ptr<EVP_PKEY, KeyFree>;
using Cert = std::unique_ptr<X509, CertFree>;

std::optional<std::string> write_file(const fs::path& p, const std::string& text, bool secret) {
    std::error_code ec;
    fs::create_directories(p.parent_path(), ec);
    std::ofstream f(p, std::ios::binary | std::ios::trunc);
    if (!f) {
        return "cannot write " + p.string();
    }
    if (secret) {
        ::chmod(p.c_str(), 0600);  // before the key is in it
    }
    f << text;
    f.close();
    return f ? std::nullopt : std::optional<std::string>("cannot write " + p.string());
}

std::optional<std::string> read_file(const fs::path& p, std::string& out) {
    std::ifstream f(p, std::ios::binary);
    if (!f) {
        return std::string("missing ") + p.string();
    }
    std::stringstream s;
    s << f.rdbuf();
    out = s.str();
    return std::nullopt;
}

std::string pem_of(const std::function<int(BIO*)>& write) {
    Bio b(BIO_new(BIO_s_mem()));
    if (!b || write(b.get()) != 1) {
        return {};
    }
    BUF_MEM* m = nullptr;
    BIO_get_mem_ptr(b.get(), &m);
    return std::string(m->data, m->length);
}

Cert read_cert(const std::string& pem) {
    Bio b(BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())));
    return Cert(b ? PEM_read_bio_X509(b.get(), nullptr, nullptr, nullptr) : nullptr);
}

Key read_key(const std::string& pem) {
    Bio b(BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())));
    return Key(b ? PEM_read_bio_PrivateKey(b.get(), nullptr, nullptr, nullptr) : nullptr);
}

std::string common_name(X509* x) {
    char cn[256] = {};
    X509_NAME_get_text_by_NID(X509_get_subject_name(x), NID_commonName, cn, sizeof cn);
    return cn;
}

// A certificate for `cn`, signed by `issuer_key` (itself when `issuer` is null: the CA).
Cert make_cert(const std::string& cn, EVP_PKEY* key, X509* issuer, EVP_PKEY* issuer_key,
               std::int64_t serial, std::int64_t not_before_s, std::int64_t not_after_s) {
    Cert x(X509_new());
    if (!x) {
        return {};
    }
    X509_set_version(x.get(), 2);
    ASN1_INTEGER_set_int64(X509_get_serialNumber(x.get()), serial);
    ASN1_TIME_set(X509_getm_notBefore(x.get()), static_cast<std::time_t>(not_before_s));
    ASN1_TIME_set(X509_getm_notAfter(x.get()), static_cast<std::time_t>(not_after_s));
    X509_set_pubkey(x.get(), key);
    X509_NAME* name = X509_get_subject_name(x.get());
    X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_UTF8,
                               reinterpret_cast<const unsigned char*>(cn.c_str()), -1, -1, 0);
    X509_set_issuer_name(x.get(), issuer ? X509_get_subject_name(issuer) : name);
    X509V3_CTX ctx;
    X509V3_set_ctx(&ctx, issuer ? issuer : x.get(), x.get(), nullptr, nullptr, 0);
    const auto extend = [&](int nid, const char* value) {
        X509_EXTENSION* e = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value);
        if (e != nullptr) {
            X509_add_ext(x.get(), e, -1);
            X509_EXTENSION_free(e);
        }
    };
    if (issuer == nullptr) {
        extend(NID_basic_constraints, "critical,CA:TRUE");
        extend(NID_key_usage,
               "critical,keyCertSign,cRLSign,digitalSignature");  // signs the documents
    } else {
        extend(NID_basic_constraints, "critical,CA:FALSE");
        extend(NID_key_usage, "critical,digitalSignature,keyAgreement");
    }
    if (X509_sign(x.get(), issuer_key, EVP_sha256()) == 0) {
        return {};
    }
    return x;
}

// S/MIME, clear-signed as text: what `openssl smime -sign -text` writes and Fast DDS reads.
std::string smime_sign(const std::string& text, X509* ca, EVP_PKEY* ca_key) {
    const int flags = PKCS7_DETACHED | PKCS7_TEXT;
    Bio in(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
    std::unique_ptr<PKCS7, Pkcs7Free> p7(PKCS7_sign(ca, ca_key, nullptr, in.get(), flags));
    if (!p7) {
        return {};
    }
    Bio again(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
    return pem_of([&](BIO* out) { return SMIME_write_PKCS7(out, p7.get(), again.get(), flags); });
}

std::string between(const std::string& text, std::string_view open, std::string_view close) {
    const auto a = text.find(open);
    if (a == std::string::npos) {
        return {};
    }
    const auto b = text.find(close, a + open.size());
    return b == std::string::npos ? std::string()
                                  : text.substr(a + open.size(), b - a - open.size());
}

}  // namespace

const Role& role_of(std::string_view program, std::span<const std::string> args) {
    const auto slash = program.rfind('/');
    const std::string_view p =
        slash == std::string_view::npos ? program : program.substr(slash + 1);
    if (p == "cfguard-gateway") {
        return role_named("gateway");
    }
    if (p == "cfguard-residual" || p == "cfguard-outage" || p == "cfguard-deck" ||
        p == "cfguard-unbalance") {
        return role_named("detector");
    }
    if (p == "cfguard-arbiter") {
        return role_named("arbiter");
    }
    if (p == "cfguard-dashboard") {
        return role_named("dashboard");
    }
    if (p == "cfguard-recorder") {
        return role_named("recorder");
    }
    if (p == "cfguard" && !args.empty() && args.front() == "replay") {
        return role_named("replay");
    }
    return role_named("tools");
}

std::string default_identity(std::string_view service) {
    constexpr std::array<std::string_view, 8> kServices{
        "cfguard-gateway",   "cfguard-residual", "cfguard-outage",   "cfguard-deck",
        "cfguard-unbalance", "cfguard-arbiter",  "cfguard-recorder", "cfguard-dashboard"};
    if (std::find(kServices.begin(), kServices.end(), service) != kServices.end()) {
        return std::string(service.substr(8));
    }
    return service == "cfguard-replay" ? "replay" : "tools";
}

std::optional<std::string> check_identity_name(std::string_view name) {
    const bool ok =
        !name.empty() && name.size() <= 32 && name != "private" &&
        std::all_of(name.begin(), name.end(), [](char c) {
            return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' || c == '_';
        });
    if (ok) {
        return std::nullopt;
    }
    return "identity '" + std::string(name) +
           "' must be 1 to 32 of a-z, 0-9, '-' and '_' (and not 'private')";
}

std::string governance_xml() {
    std::ostringstream x;
    x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
         "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
         "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/"
         "omg_shared_ca_governance.xsd\">\n"
         "  <domain_access_rules>\n"
         "    <domain_rule>\n"
         "      "
      << kDomains
      << "\n"
         "      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
         "      <enable_join_access_control>true</enable_join_access_control>\n"
         "      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>\n"
         "      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>\n"
         "      <rtps_protection_kind>NONE</rtps_protection_kind>\n"
         "      <topic_access_rules>\n";
    const auto rule = [&](std::string_view topics, std::string_view protection) {
        x << "        <topic_rule>\n"
             "          <topic_expression>"
          << topics
          << "</topic_expression>\n"
             "          <enable_discovery_protection>true</enable_discovery_protection>\n"
             "          <enable_liveliness_protection>false</enable_liveliness_protection>\n"
             "          <enable_read_access_control>true</enable_read_access_control>\n"
             "          <enable_write_access_control>true</enable_write_access_control>\n"
             "          <metadata_protection_kind>"
          << protection
          << "</metadata_protection_kind>\n"
             "          <data_protection_kind>"
          << protection
          << "</data_protection_kind>\n"
             "        </topic_rule>\n";
    };
    for (const auto t : kEncrypted) {
        rule(t, "ENCRYPT");
    }
    rule("*", "SIGN");  // the first rule that matches a topic is its rule
    x << "      </topic_access_rules>\n"
         "    </domain_rule>\n"
         "  </domain_access_rules>\n"
         "</dds>\n";
    return x.str();
}

std::string permissions_xml(std::string_view identity, const Role& role, std::int64_t not_before_s,
                            std::int64_t not_after_s) {
    std::ostringstream x;
    x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
         "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
         "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/"
         "omg_shared_ca_permissions.xsd\">\n"
         "  <permissions>\n"
         "    <grant name=\""
      << role.name
      << "\">\n"
         "      <subject_name>CN="
      << identity
      << "</subject_name>\n"
         "      <validity><not_before>"
      << iso8601(not_before_s) << "</not_before><not_after>" << iso8601(not_after_s)
      << "</not_after></validity>\n"
         "      <allow_rule>\n"
         "        "
      << kDomains << "\n";
    if (!role.publish.empty()) {
        x << "        <publish><topics>";
        for (const auto t : role.publish) {
            x << "<topic>" << t << "</topic>";
        }
        x << "</topics></publish>\n";
    }
    x << "        <subscribe><topics><topic>cfguard/*</topic></topics></subscribe>\n"
         "      </allow_rule>\n"
         "      <default>DENY</default>\n"
         "    </grant>\n"
         "  </permissions>\n"
         "</dds>\n";
    return x.str();
}

std::variant<std::vector<std::string>, std::string> init(const InitOptions& o) {
    const fs::path dir(o.dir);
    for (const auto& id : o.identities) {
        if (auto e = check_identity_name(id.name)) {
            return *e;
        }
    }
    const std::int64_t not_after = o.now_s + static_cast<std::int64_t>(o.days) * 86400;
    // Serials unique under the CA, also across runs that add identities: random, 62 bits.
    std::random_device random;
    const auto serial = [&random] {
        return static_cast<std::int64_t>((static_cast<std::uint64_t>(random()) << 30) ^ random()) &
               0x3fffffffffffffff;
    };
    // The CA: kept when there is one, so that identities can be added to a lab later.
    const fs::path ca_pem = dir / "ca.pem";
    const fs::path ca_key_pem = dir / "private" / "ca.key";
    Cert ca;
    Key ca_key;
    std::string text;
    if (fs::exists(ca_pem)) {
        std::string key_text;
        if (auto e = read_file(ca_pem, text)) {
            return *e;
        }
        if (auto e = read_file(ca_key_pem, key_text)) {
            return *e + " (the CA's key, needed to add identities)";
        }
        ca = read_cert(text);
        ca_key = read_key(key_text);
        if (!ca || !ca_key || X509_check_private_key(ca.get(), ca_key.get()) != 1) {
            return ca_pem.string() + " and " + ca_key_pem.string() + " are not a CA and its key";
        }
    } else {
        ca_key = Key(EVP_EC_gen("P-256"));
        ca = ca_key ? make_cert("cfguard lab CA", ca_key.get(), nullptr, ca_key.get(), serial(),
                                o.now_s, o.now_s + 10LL * 365 * 86400)
                    : Cert();
        if (!ca) {
            return "cannot make the CA: " + openssl_error();
        }
        const auto key_pem = pem_of([&](BIO* b) {
            return PEM_write_bio_PrivateKey(b, ca_key.get(), nullptr, nullptr, 0, nullptr, nullptr);
        });
        if (auto e = write_file(ca_key_pem, key_pem, true)) {
            return *e;
        }
        ::chmod(ca_key_pem.parent_path().c_str(), 0700);
        if (auto e = write_file(
                ca_pem, pem_of([&](BIO* b) { return PEM_write_bio_X509(b, ca.get()); }), false)) {
            return *e;
        }
    }
    const std::string governance = governance_xml();
    const std::string signed_governance = smime_sign(governance, ca.get(), ca_key.get());
    if (signed_governance.empty()) {
        return "cannot sign the governance: " + openssl_error();
    }
    if (auto e = write_file(dir / "governance.xml", governance, false)) {
        return *e;
    }
    if (auto e = write_file(dir / "governance.p7s", signed_governance, false)) {
        return *e;
    }
    std::vector<std::string> made;
    for (const auto& id : o.identities) {
        const fs::path d = dir / id.name;
        if (fs::exists(d / "cert.pem")) {
            continue;
        }
        Key key(EVP_EC_gen("P-256"));
        Cert cert = key ? make_cert(id.name, key.get(), ca.get(), ca_key.get(), serial(), o.now_s,
                                    not_after)
                        : Cert();
        if (!cert) {
            return "cannot make the certificate of " + id.name + ": " + openssl_error();
        }
        const std::string permissions = permissions_xml(id.name, *id.role, o.now_s, not_after);
        const std::string signed_permissions = smime_sign(permissions, ca.get(), ca_key.get());
        if (signed_permissions.empty()) {
            return "cannot sign the permissions of " + id.name + ": " + openssl_error();
        }
        const auto key_pem = pem_of([&](BIO* b) {
            return PEM_write_bio_PrivateKey(b, key.get(), nullptr, nullptr, 0, nullptr, nullptr);
        });
        for (auto [file, content, secret] :
             {std::tuple{"key.pem", key_pem, true},
              std::tuple{"cert.pem",
                         pem_of([&](BIO* b) { return PEM_write_bio_X509(b, cert.get()); }), false},
              std::tuple{"permissions.xml", permissions, false},
              std::tuple{"permissions.p7s", signed_permissions, false}}) {
            if (auto e = write_file(d / file, content, secret)) {
                return *e;
            }
        }
        made.push_back(id.name);
    }
    return made;
}

std::variant<IdentityFiles, std::string> check_identity(const std::string& dir,
                                                        const std::string& identity,
                                                        std::int64_t now_s) {
    if (auto e = check_identity_name(identity)) {
        return *e;
    }
    const fs::path d = fs::path(dir) / identity;
    IdentityFiles f{(fs::path(dir) / "ca.pem").string(),
                    (d / "cert.pem").string(),
                    (d / "key.pem").string(),
                    (fs::path(dir) / "governance.p7s").string(),
                    (d / "permissions.p7s").string(),
                    {}};
    std::string ca_text;
    std::string cert_text;
    std::string key_text;
    std::string governance;
    std::string permissions;
    for (auto [path, out] :
         {std::pair{&f.ca, &ca_text}, std::pair{&f.certificate, &cert_text},
          std::pair{&f.private_key, &key_text}, std::pair{&f.governance, &governance},
          std::pair{&f.permissions, &permissions}}) {
        if (auto e = read_file(*path, *out)) {
            return *e + " (cfguard security init " + dir + " makes it)";
        }
    }
    const Cert ca = read_cert(ca_text);
    const Cert cert = read_cert(cert_text);
    const Key key = read_key(key_text);
    if (!ca || !cert) {
        return (ca ? f.certificate : f.ca) + " is not a PEM certificate";
    }
    if (!key) {
        return f.private_key + " is not a PEM private key";
    }
    if (X509_verify(cert.get(), X509_get0_pubkey(ca.get())) != 1) {
        return f.certificate + " is not signed by the lab's CA " + f.ca;
    }
    if (X509_check_private_key(cert.get(), key.get()) != 1) {
        return f.private_key + " is not the key of " + f.certificate;
    }
    std::time_t now = static_cast<std::time_t>(now_s);
    if (X509_cmp_time(X509_get0_notBefore(cert.get()), &now) > 0) {
        return f.certificate + " is not valid yet";
    }
    if (X509_cmp_time(X509_get0_notAfter(cert.get()), &now) < 0) {
        return f.certificate +
               " has expired: renew it with cfguard security init (after "
               "removing " +
               d.string() + ")";
    }
    if (common_name(cert.get()) != identity) {
        return f.certificate + " is the certificate of '" + common_name(cert.get()) +
               "', not of '" + identity + "'";
    }
    // The signed permissions carry their text in the clear: their grant must name this subject.
    const std::string subject = between(permissions, "<subject_name>", "</subject_name>");
    if (subject != "CN=" + identity) {
        return f.permissions + " grants '" + subject + "', not CN=" + identity +
               ": the permissions of another identity";
    }
    f.role = between(permissions, "<grant name=\"", "\"");
    return f;
}

}  // namespace cfguard::security
