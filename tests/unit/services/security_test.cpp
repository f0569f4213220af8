// SPDX-License-Identifier: Apache-2.0
// DDS-Security's roles, documents and identities (services/security): who may write what, as
// the lab's rules say, and the sentences a bad identity gets before Fast DDS sees it.
#include "security.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace cfguard::security {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> publish_of(std::string_view program) {
    const Role& r = role_of(program);
    return {r.publish.begin(), r.publish.end()};
}

TEST(SecurityRoles, OnlyTheArbiterWritesOverridesAndEachRoleWritesItsOwnTopics) {
    using V = std::vector<std::string>;
    EXPECT_EQ(publish_of("cfguard-gateway"), (V{"cfguard/telemetry/*", "cfguard/override/ack"}));
    for (const char* detector :
         {"cfguard-residual", "cfguard-outage", "cfguard-deck", "cfguard-unbalance"}) {
        EXPECT_EQ(publish_of(detector),
                  (V{"cfguard/fault/event", "cfguard/health/*", "cfguard/service/heartbeat"}))
            << detector;
    }
    EXPECT_EQ(publish_of("cfguard-arbiter"),
              (V{"cfguard/override/command", "cfguard/fault/event", "cfguard/fault/fleet",
                 "cfguard/service/heartbeat"}));
    EXPECT_EQ(publish_of("cfguard-dashboard"), (V{"cfguard/operator/request"}));
    EXPECT_EQ(publish_of("cfguard-recorder"), V{});
    EXPECT_EQ(publish_of("cfguard"), V{}) << "echo, watch, topics read only";
    // Overrides: the arbiter, and replay (a recording's overrides, off a live lab).
    for (const Role& r : kRoles) {
        const bool writes = std::find(r.publish.begin(), r.publish.end(),
                                      "cfguard/override/command") != r.publish.end();
        EXPECT_EQ(writes, r.name == "arbiter" || r.name == "replay") << r.name;
    }
}

TEST(SecurityRoles, AProgramsRoleAndItsDefaultIdentity) {
    EXPECT_EQ(role_of("/usr/bin/cfguard-gateway").name, "gateway");
    const std::array<std::string, 2> replay{"replay", "--speed"};
    EXPECT_EQ(role_of("cfguard", replay).name, "replay");
    const std::array<std::string, 1> ds{"discovery-server"};
    EXPECT_EQ(role_of("cfguard", ds).name, "tools");
    EXPECT_EQ(role_of("/bin/sh").name, "tools") << "anything else reads only";
    EXPECT_EQ(default_identity("cfguard-residual"), "residual");
    EXPECT_EQ(default_identity("cfguard-echo"), "tools");
    EXPECT_EQ(default_identity("cfguard-replay"), "replay");
    EXPECT_FALSE(check_identity_name("deck-2_b"));
    EXPECT_TRUE(check_identity_name("Gateway"));
    EXPECT_TRUE(check_identity_name("private"));
    EXPECT_TRUE(check_identity_name("../ca"));
    EXPECT_TRUE(check_identity_name(""));
}

TEST(SecurityDocuments, PermissionsGrantTheSubjectItsTopicsAndDenyTheRest) {
    const std::string x = permissions_xml("deck", role_of("cfguard-deck"), 0, 86400);
    EXPECT_NE(x.find("<grant name=\"detector\">"), std::string::npos);
    EXPECT_NE(x.find("<subject_name>CN=deck</subject_name>"), std::string::npos);
    EXPECT_NE(x.find("<not_before>1970-01-01T00:00:00</not_before>"
                     "<not_after>1970-01-02T00:00:00</not_after>"),
              std::string::npos);
    EXPECT_NE(x.find("<publish><topics><topic>cfguard/fault/event</topic><topic>cfguard/health/*"
                     "</topic><topic>cfguard/service/heartbeat</topic></topics></publish>"),
              std::string::npos);
    EXPECT_NE(x.find("<subscribe><topics><topic>cfguard/*</topic></topics></subscribe>"),
              std::string::npos);
    EXPECT_NE(x.find("<default>DENY</default>"), std::string::npos);
    EXPECT_EQ(permissions_xml("r", role_of("cfguard-recorder"), 0, 1).find("<publish>"),
              std::string::npos)
        << "a role that writes nothing has no publish rule";
}

TEST(SecurityDocuments, TheGovernanceRequiresAuthenticationAndEncryptsEveryCfguardTopic) {
    const std::string g = governance_xml();
    EXPECT_NE(g.find("<allow_unauthenticated_participants>false"), std::string::npos);
    EXPECT_NE(g.find("<enable_join_access_control>true"), std::string::npos);
    EXPECT_NE(g.find("<discovery_protection_kind>ENCRYPT"), std::string::npos);
    const auto rule = g.find("<topic_expression>cfguard/*</topic_expression>");
    ASSERT_NE(rule, std::string::npos);
    const auto end = g.find("</topic_rule>", rule);
    const std::string r = g.substr(rule, end - rule);
    EXPECT_NE(r.find("<data_protection_kind>ENCRYPT"), std::string::npos);
    EXPECT_NE(r.find("<metadata_protection_kind>ENCRYPT"), std::string::npos);
    EXPECT_NE(r.find("<enable_write_access_control>true"), std::string::npos);
    EXPECT_LT(rule, g.find("<topic_expression>*</topic_expression>")) << "the first match rules";
}

class SecurityIdentity : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() /
               ("cfguard-security-test-" + std::to_string(::getpid()) + "-" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    std::string make(std::int64_t now_s, std::vector<std::string> names, int days = 365) {
        InitOptions o;
        o.dir = dir_.string();
        o.now_s = now_s;
        o.days = days;
        for (const auto& n : names) {
            o.identities.push_back({n, &role_of("cfguard-" + n)});
        }
        const auto r = init(o);
        return std::holds_alternative<std::string>(r) ? std::get<std::string>(r) : "";
    }
    std::string error_of(const std::string& identity, std::int64_t now_s) const {
        const auto r = check_identity(dir_.string(), identity, now_s);
        return std::holds_alternative<std::string>(r) ? std::get<std::string>(r) : "";
    }
    static std::string read(const fs::path& p) {
        std::ifstream f(p);
        std::stringstream s;
        s << f.rdbuf();
        return s.str();
    }
    fs::path dir_;
    const std::int64_t now_ = static_cast<std::int64_t>(std::time(nullptr));
};

TEST_F(SecurityIdentity, AFreshIdentityChecksOutWithItsRole) {
    ASSERT_EQ(make(now_, {"gateway", "arbiter"}), "");
    const auto r = check_identity(dir_.string(), "arbiter", now_ + 60);
    ASSERT_TRUE(std::holds_alternative<IdentityFiles>(r)) << std::get<std::string>(r);
    const auto& f = std::get<IdentityFiles>(r);
    EXPECT_EQ(f.role, "arbiter");
    EXPECT_EQ(f.certificate, (dir_ / "arbiter" / "cert.pem").string());
    EXPECT_EQ(f.governance, (dir_ / "governance.p7s").string());
    EXPECT_EQ(fs::status(dir_ / "arbiter" / "key.pem").permissions() & fs::perms::all,
              fs::perms::owner_read | fs::perms::owner_write)
        << "a key is its owner's alone";
    EXPECT_EQ(fs::status(dir_ / "private" / "ca.key").permissions() & fs::perms::all,
              fs::perms::owner_read | fs::perms::owner_write);
}

TEST_F(SecurityIdentity, ExpiredAndNotYetValidCertificatesAreSentences) {
    ASSERT_EQ(make(now_ - 400 * 86400LL, {"deck"}), "");  // valid for 365 days, 400 days ago
    EXPECT_NE(error_of("deck", now_).find("deck/cert.pem has expired"), std::string::npos)
        << error_of("deck", now_);
    EXPECT_NE(error_of("deck", now_ - 401 * 86400LL).find("is not valid yet"), std::string::npos);
}

TEST_F(SecurityIdentity, AMissingFileOrAnotherIdentitysKeyOrPermissionsAreNamed) {
    ASSERT_EQ(make(now_, {"gateway", "arbiter"}), "");
    EXPECT_EQ(error_of("nosuch", now_), "missing " + (dir_ / "nosuch" / "cert.pem").string() +
                                            " (cfguard security init " + dir_.string() +
                                            " makes it)");
    fs::copy_file(dir_ / "arbiter" / "permissions.p7s", dir_ / "gateway" / "permissions.p7s",
                  fs::copy_options::overwrite_existing);
    EXPECT_NE(error_of("gateway", now_).find("grants 'CN=arbiter', not CN=gateway"),
              std::string::npos)
        << error_of("gateway", now_);
    fs::copy_file(dir_ / "gateway" / "key.pem", dir_ / "arbiter" / "key.pem",
                  fs::copy_options::overwrite_existing);
    EXPECT_NE(error_of("arbiter", now_).find("arbiter/key.pem is not the key of"),
              std::string::npos)
        << error_of("arbiter", now_);
    EXPECT_NE(error_of("../x", now_).find("must be 1 to 32 of a-z"), std::string::npos);
}

TEST_F(SecurityIdentity, ACertificateOfAnotherCaIsRefused) {
    ASSERT_EQ(make(now_, {"deck"}), "");
    const fs::path other = dir_.string() + "-other";
    fs::remove_all(other);
    InitOptions o;
    o.dir = other.string();
    o.now_s = now_;
    o.identities.push_back({"deck", &role_of("cfguard-deck")});
    ASSERT_TRUE(std::holds_alternative<std::vector<std::string>>(init(o)));
    fs::copy_file(other / "deck" / "cert.pem", dir_ / "deck" / "cert.pem",
                  fs::copy_options::overwrite_existing);
    fs::remove_all(other);
    EXPECT_NE(error_of("deck", now_).find("is not signed by the lab's CA"), std::string::npos)
        << error_of("deck", now_);
}

TEST_F(SecurityIdentity, ASecondInitKeepsTheCaAndItsIdentitiesAndAddsTheMissingOnes) {
    ASSERT_EQ(make(now_, {"gateway"}), "");
    const std::string ca = read(dir_ / "ca.pem");
    const std::string cert = read(dir_ / "gateway" / "cert.pem");
    ASSERT_EQ(make(now_, {"gateway", "dashboard"}), "");
    EXPECT_EQ(read(dir_ / "ca.pem"), ca);
    EXPECT_EQ(read(dir_ / "gateway" / "cert.pem"), cert);
    EXPECT_EQ(error_of("dashboard", now_), "") << "signed by the same CA";
}

}  // namespace
}  // namespace cfguard::security
