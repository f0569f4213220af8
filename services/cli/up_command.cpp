// SPDX-License-Identifier: Apache-2.0
#include "up_command.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <thread>

namespace cfguard::svc {

using Clock = std::chrono::steady_clock;

namespace {

const char* kColors[] = {"\033[36m", "\033[33m", "\033[35m", "\033[32m", "\033[34m", "\033[31m"};

struct Child {
    explicit Child(const LabProcess& p)
        : service(p.service), path(p.path), environment(p.environment) {}
    LabService service;
    std::string path;
    std::vector<std::pair<std::string, std::string>> environment;
    pid_t pid = -1;
    int fd = -1;
    std::string partial;
    int restarts = 0;
    Clock::time_point started{};
    Clock::time_point next_start{};
    bool finished = false;  // exited and not to be restarted
    const char* color = "";
};

std::vector<char*> argv_of(const std::string& path, const std::vector<std::string>& args,
                           std::vector<std::string>& storage) {
    storage.clear();
    storage.push_back(path);
    storage.insert(storage.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& s : storage) {
        argv.push_back(s.data());
    }
    argv.push_back(nullptr);
    return argv;
}

bool spawn(Child& c, std::ostream& err) {
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0) {
        err << "cfguard up: pipe: " << std::strerror(errno) << '\n';
        return false;
    }
    std::vector<std::string> storage;
    auto argv = argv_of(c.path, c.service.args, storage);
    const pid_t parent = ::getpid();
    const pid_t pid = ::fork();
    if (pid < 0) {
        err << "cfguard up: fork: " << std::strerror(errno) << '\n';
        ::close(fds[0]);
        ::close(fds[1]);
        return false;
    }
    if (pid == 0) {
        // No orphans: the child goes when cfguard up goes, even on SIGKILL.
        ::prctl(PR_SET_PDEATHSIG, SIGTERM);
        if (::getppid() != parent) {
            ::_exit(127);
        }
        ::dup2(fds[1], STDOUT_FILENO);
        ::dup2(fds[1], STDERR_FILENO);
        ::signal(SIGINT, SIG_DFL);
        ::signal(SIGTERM, SIG_DFL);
        for (const auto& [key, value] : c.environment) {
            ::setenv(key.c_str(), value.c_str(), 1);
        }
        ::execv(c.path.c_str(), argv.data());
        const std::string msg =
            std::string("cannot run ") + c.path + ": " + std::strerror(errno) + "\n";
        static_cast<void>(::write(STDERR_FILENO, msg.data(), msg.size()));
        ::_exit(127);
    }
    ::close(fds[1]);
    ::fcntl(fds[0], F_SETFL, O_NONBLOCK);
    c.pid = pid;
    c.fd = fds[0];
    c.started = Clock::now();
    return true;
}

void print_lines(Child& c, std::ostream& out, bool color, bool flush_partial) {
    std::size_t start = 0;
    for (;;) {
        const auto nl = c.partial.find('\n', start);
        if (nl == std::string::npos) {
            break;
        }
        out << (color ? c.color : "") << '[' << c.service.name << ']' << (color ? "\033[0m" : "")
            << ' ' << c.partial.substr(start, nl - start) << '\n';
        start = nl + 1;
    }
    c.partial.erase(0, start);
    if (flush_partial && !c.partial.empty()) {
        out << '[' << c.service.name << "] " << c.partial << '\n';
        c.partial.clear();
    }
    out.flush();
}

void drain(Child& c, std::ostream& out, bool color) {
    if (c.fd < 0) {
        return;
    }
    char buf[4096];
    for (;;) {
        const ssize_t n = ::read(c.fd, buf, sizeof buf);
        if (n > 0) {
            c.partial.append(buf, static_cast<std::size_t>(n));
            continue;
        }
        if (n == 0) {  // the child closed its end
            ::close(c.fd);
            c.fd = -1;
        }
        break;
    }
    print_lines(c, out, color, c.fd < 0);
}

std::string describe(int status) {
    if (WIFEXITED(status)) {
        return "exited with code " + std::to_string(WEXITSTATUS(status));
    }
    if (WIFSIGNALED(status)) {
        return std::string("killed by signal ") + ::strsignal(WTERMSIG(status));
    }
    return "stopped";
}

std::string command_line(const LabProcess& p) {
    std::string line = p.path;
    for (const auto& a : p.service.args) {
        line += ' ' + a;
    }
    return line;
}

// systemd restarts a failed unit after a fixed RestartSec (252, Debian 12's, has no growing
// delay). The unit's runtime directory outlives its restarts (RuntimeDirectoryPreserve=restart)
// and goes when it stops: there the failures in a row and the last start are kept, so that a
// unit waits before its process comes back as cfguard up would.
void wait_as_a_restart(const std::string& name, std::ostream& err) {
    const char* dir = std::getenv("RUNTIME_DIRECTORY");
    if (dir == nullptr || *dir == '\0') {
        return;
    }
    const auto file =
        std::filesystem::path(std::string(dir).substr(0, std::string(dir).find(':'))) / "restarts";
    const auto now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                            std::chrono::system_clock::now().time_since_epoch())
                            .count();
    int failures = 0;
    long long started_ms = 0;
    RestartDelay d{std::chrono::milliseconds(0), 0};
    if (std::ifstream in(file); in >> failures >> started_ms) {
        d = restart_delay(failures, std::chrono::milliseconds(now_ms - started_ms));
        err << "cfguard up: " << name << " starts again after " << d.failures
            << (d.failures == 1 ? " failure" : " failures") << " in a row; waiting "
            << d.wait.count() << " ms" << std::endl;
        std::this_thread::sleep_for(d.wait);
    }
    std::ofstream(file) << d.failures << ' ' << now_ms + d.wait.count() << '\n';
}

// For a systemd unit: this process becomes the lab's one process, which systemd supervises
// (its restarts, its logs); nothing of cfguard up stays between them.
int exec_one(const LabPlan& plan, const std::string& name, std::ostream& err) {
    const auto found = find_process(plan, name);
    if (const auto* e = std::get_if<std::string>(&found)) {
        err << "cfguard up: " << *e << '\n';
        return 2;
    }
    const LabProcess& p = *std::get<const LabProcess*>(found);
    if (::access(p.path.c_str(), X_OK) != 0) {
        err << "cfguard up: " << p.service.name << ": cannot run " << p.path << '\n';
        return 1;
    }
    wait_as_a_restart(p.service.name, err);
    for (const auto& [key, value] : p.environment) {
        ::setenv(key.c_str(), value.c_str(), 1);
    }
    std::vector<std::string> storage;
    auto argv = argv_of(p.path, p.service.args, storage);
    err << "cfguard up: " << p.service.name << ": " << command_line(p) << std::endl;
    ::execv(p.path.c_str(), argv.data());
    err << "cfguard up: " << p.service.name << ": cannot run " << p.path << ": "
        << std::strerror(errno) << '\n';
    return 1;
}

}  // namespace

int run_up(const UpOptions& o, const std::string& bin_dir, std::ostream& out, std::ostream& err,
           const std::atomic<bool>& stop) {
    const auto parsed = load_lab(o.config_path);
    if (const auto* e = std::get_if<std::string>(&parsed)) {
        err << "cfguard up: " << *e << '\n';
        return 2;
    }
    const LabConfig& lab = std::get<LabConfig>(parsed);

    const LabPlan plan = plan_lab(lab, bin_dir);
    // The children's environment: the lab's domain and DDS profile.
    for (const auto& [key, value] : plan.environment) {
        ::setenv(key.c_str(), value.c_str(), 1);
    }
    if (o.list) {
        for (const auto& [key, value] : plan.environment) {
            out << key << '=' << value << '\n';
        }
        for (const auto& p : plan.processes) {
            out << p.service.name << ": ";
            for (const auto& [key, value] : p.environment) {
                out << key << '=' << value << ' ';
            }
            out << command_line(p) << '\n';
        }
        return 0;
    }
    if (!o.exec.empty()) {
        return exec_one(plan, o.exec, err);
    }
    std::vector<Child> children;
    for (std::size_t i = 0; i < plan.processes.size(); ++i) {
        Child& c = children.emplace_back(plan.processes[i]);
        c.color = kColors[i % std::size(kColors)];
        if (::access(c.path.c_str(), X_OK) != 0) {
            err << "cfguard up: " << c.service.name << ": cannot run " << c.path << '\n';
            return 1;
        }
    }
    err << "cfguard up: " << children.size() << " processes on DDS domain " << lab.domain
        << (lab.vehicles.empty()
                ? ""
                : ", " + std::to_string(lab.vehicles.size()) + " simulated vehicles")
        << "; Ctrl-C stops them all\n";
    for (auto& c : children) {
        if (!spawn(c, err)) {
            return 1;
        }
        if (&c == &children.front() && !lab.vehicles.empty()) {
            std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the sim binds first
        }
    }
    const auto begin = Clock::now();
    bool stopping = false;
    Clock::time_point stop_deadline{};
    for (;;) {
        std::vector<pollfd> pfds;
        for (auto& c : children) {
            if (c.fd >= 0) {
                pfds.push_back({c.fd, POLLIN, 0});
            }
        }
        ::poll(pfds.data(), pfds.size(), 100);
        for (auto& c : children) {
            drain(c, out, o.color);
        }
        const auto now = Clock::now();
        // Exits and restarts.
        for (auto& c : children) {
            if (c.pid <= 0) {
                continue;
            }
            int status = 0;
            if (::waitpid(c.pid, &status, WNOHANG) != c.pid) {
                continue;
            }
            drain(c, out, o.color);
            c.pid = -1;
            const bool failed = !(WIFEXITED(status) && WEXITSTATUS(status) == 0);
            const bool restart =
                !stopping && (c.service.restart == RestartPolicy::kAlways ||
                              (c.service.restart == RestartPolicy::kOnFailure && failed));
            err << "cfguard up: " << c.service.name << " " << describe(status);
            if (restart) {
                const auto d = restart_delay(
                    c.restarts,
                    std::chrono::duration_cast<std::chrono::milliseconds>(now - c.started));
                c.restarts = d.failures;
                const auto delay = d.wait;
                c.next_start = now + delay;
                err << "; restarting in " << delay.count() << " ms";
            } else {
                c.finished = true;
            }
            err << '\n';
        }
        for (auto& c : children) {
            if (c.pid <= 0 && !c.finished && !stopping && now >= c.next_start) {
                if (c.fd >= 0) {
                    ::close(c.fd);
                    c.fd = -1;
                }
                spawn(c, err);
            }
        }
        const bool timed_out =
            o.duration_s > 0.0 && now - begin >= std::chrono::duration<double>(o.duration_s);
        if (!stopping && (stop.load() || timed_out)) {
            stopping = true;
            stop_deadline = now + std::chrono::seconds(5);
            err << "cfguard up: stopping\n";
            for (auto& c : children) {
                if (c.pid > 0) {
                    ::kill(c.pid, SIGTERM);
                }
            }
        }
        bool alive = false;
        for (const auto& c : children) {
            alive = alive || c.pid > 0;
        }
        if (stopping && !alive) {
            break;
        }
        if (stopping && now >= stop_deadline) {
            for (auto& c : children) {
                if (c.pid > 0) {
                    err << "cfguard up: " << c.service.name << " did not stop in 5 s: SIGKILL\n";
                    ::kill(c.pid, SIGKILL);
                }
            }
            stop_deadline = now + std::chrono::seconds(5);
        }
        if (!stopping && !alive) {
            bool pending = false;
            for (const auto& c : children) {
                pending = pending || !c.finished;
            }
            if (!pending) {
                err << "cfguard up: every process has ended\n";
                break;
            }
        }
    }
    for (auto& c : children) {
        drain(c, out, o.color);
        if (c.fd >= 0) {
            ::close(c.fd);
        }
    }
    return 0;
}

}  // namespace cfguard::svc
