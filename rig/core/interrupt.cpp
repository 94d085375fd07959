#include "rig/core/interrupt.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <memory>
#include <stdexcept>

#include <fmt/format.h>

namespace rig::core {
namespace {

constexpr int kSignals[] = {SIGINT, SIGTERM, SIGHUP};
std::atomic<int> g_received{0};
int g_pipe[2] = {-1, -1};
struct sigaction g_previous[3];
std::atomic<bool> g_installed{false};
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler needs a lock-free flag");

extern "C" void on_interrupt(int signo) {
  int none = 0;
  if (!g_received.compare_exchange_strong(none, signo)) ::_exit(128 + signo);  // the second one: at once
  const unsigned char b = static_cast<unsigned char>(signo);
  const int saved = errno;
  [[maybe_unused]] const ssize_t n = ::write(g_pipe[1], &b, 1);
  errno = saved;
}

}  // namespace

std::string signal_name(int signo) {
  switch (signo) {
    case SIGINT: return "SIGINT";
    case SIGTERM: return "SIGTERM";
    case SIGHUP: return "SIGHUP";
    default: return fmt::format("signal {}", signo);
  }
}

int InterruptWatch::received() noexcept { return g_received.load(); }

InterruptWatch::InterruptWatch(Handler handler) : handler_(std::move(handler)) {
  if (g_installed.exchange(true)) throw std::logic_error("InterruptWatch: one at a time");
  if (::pipe2(g_pipe, O_CLOEXEC) != 0) {
    g_installed = false;
    throw std::runtime_error(fmt::format("InterruptWatch: pipe: {}", std::strerror(errno)));
  }
  g_received = 0;
  watcher_ = std::thread([this] {
    for (;;) {
      unsigned char b = 0;
      const ssize_t n = ::read(g_pipe[0], &b, 1);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0 || b == 0) return;  // closed, or the destructor's wake-up
      handler_(b);
    }
  });
  struct sigaction sa{};
  sa.sa_handler = on_interrupt;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;  // the run threads' blocking calls go on; the watcher acts
  for (std::size_t i = 0; i < 3; ++i) ::sigaction(kSignals[i], &sa, &g_previous[i]);
}

InterruptWatch::~InterruptWatch() {
  for (std::size_t i = 0; i < 3; ++i) ::sigaction(kSignals[i], &g_previous[i], nullptr);
  const unsigned char stop = 0;
  [[maybe_unused]] const ssize_t n = ::write(g_pipe[1], &stop, 1);
  if (watcher_.joinable()) watcher_.join();
  ::close(g_pipe[0]);
  ::close(g_pipe[1]);
  g_pipe[0] = g_pipe[1] = -1;
  g_installed = false;
}

// ---- RunControl ----

RunControl::RunControl(unsigned slots) : jobs_(slots), active_(slots, false) {
  for (unsigned i = 0; i < slots; ++i) observers_.push_back(std::make_unique<SlotObserver>(*this, i));
}

void RunControl::park_if_stopped(std::unique_lock<std::mutex>& lock) {
  if (stopped_ || InterruptWatch::received() != 0) never_.wait(lock, [] { return false; });
}

void RunControl::start(unsigned slot, Job job) {
  std::unique_lock lock(mutex_);
  park_if_stopped(lock);
  job.started = std::chrono::steady_clock::now();
  jobs_.at(slot) = std::move(job);
  active_.at(slot) = true;
}

void RunControl::done(unsigned slot) {
  std::unique_lock lock(mutex_);
  active_.at(slot) = false;
  jobs_.at(slot) = Job{};
}

RunObserver& RunControl::observer(unsigned slot, RunObserver* next) {
  observers_.at(slot)->next = next;
  return *observers_.at(slot);
}

bool RunControl::stopped() const {
  std::lock_guard lock(mutex_);
  return stopped_;
}

void RunControl::SlotObserver::phase_started(Phase phase) {
  {
    std::unique_lock lock(control_.mutex_);
    control_.park_if_stopped(lock);
    control_.jobs_.at(slot_).phase = phase;
  }
  if (next) next->phase_started(phase);
}

void RunControl::SlotObserver::board_process(long pid) {
  {
    std::unique_lock lock(control_.mutex_);
    if (control_.stopped_) ::kill(static_cast<pid_t>(pid), SIGTERM);  // spawned while the watcher stopped the rest
    control_.park_if_stopped(lock);
    control_.jobs_.at(slot_).board_pids.push_back(pid);
  }
  if (next) next->board_process(pid);
}

void RunControl::SlotObserver::recording(const std::function<void()>& record) {
  std::unique_lock lock(control_.mutex_);
  control_.park_if_stopped(lock);
  record();  // under the lock: the watcher sees the run before this step or after it
  // The sinks' finish() (the runner enters phase record first): the run is complete, and an
  // interrupt from here on must not record it again.
  if (control_.jobs_.at(slot_).phase == Phase::record) control_.active_.at(slot_) = false;
}

std::vector<RunControl::Job> RunControl::stop_all(std::chrono::milliseconds grace) {
  std::unique_lock lock(mutex_);
  stopped_ = true;
  std::vector<Job> running;
  for (std::size_t i = 0; i < jobs_.size(); ++i)
    if (active_[i]) running.push_back(jobs_[i]);
  std::vector<pid_t> pids;
  for (const auto& j : running)
    for (long pid : j.board_pids) pids.push_back(static_cast<pid_t>(pid));
  for (pid_t pid : pids) ::kill(pid, SIGTERM);
  // Reap them (a run thread's transport may reap one first: ECHILD then means it is gone).
  const auto deadline = std::chrono::steady_clock::now() + grace;
  for (pid_t pid : pids) {
    for (;;) {
      int status = 0;
      const pid_t r = ::waitpid(pid, &status, WNOHANG);
      if (r == pid || (r < 0 && errno != EINTR)) break;
      if (std::chrono::steady_clock::now() >= deadline) {
        ::kill(pid, SIGKILL);
        while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
        }
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  return running;
}

}  // namespace rig::core
