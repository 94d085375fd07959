// Interrupted runs (docs/database.md "Interrupted runs", docs/lab.md): SIGINT, SIGTERM or SIGHUP during
// `rig run`. The run threads are not asked to unwind (a model fit or a blocked read would not
// notice); instead a watcher thread, woken through a self-pipe by the async-signal handler,
// stops every run where it is (RunControl), stops the emulators they spawned, records the runs as
// aborted on a database connection of its own, writes the JUnit file a last time, and ends the
// process with 128 + the signal number. A second signal while that happens exits at once.
//
// Threading: one InterruptWatch per process at a time (it owns the three signal dispositions).
// RunControl is shared by the job threads and the watcher.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "rig/core/phases.hpp"
#include "rig/core/runner.hpp"

namespace rig::core {

class DatabaseSink;

// "SIGINT", "SIGTERM", "SIGHUP", else "signal N".
std::string signal_name(int signo);

class InterruptWatch {
 public:
  using Handler = std::function<void(int signo)>;  // runs on the watcher thread; normally ends the process
  explicit InterruptWatch(Handler handler);        // installs the handlers for SIGINT, SIGTERM, SIGHUP
  ~InterruptWatch();                               // restores the previous dispositions
  InterruptWatch(const InterruptWatch&) = delete;
  InterruptWatch& operator=(const InterruptWatch&) = delete;
  // The first signal received, 0 while none (set by the async-signal handler itself).
  static int received() noexcept;

 private:
  Handler handler_;
  std::thread watcher_;
};

// The runs in progress, one slot per job thread. The job threads report each step; once the
// watcher has stopped everything, a thread that reaches its next step waits there for the end of
// the process.
class RunControl {
 public:
  struct Job {
    const Scenario* scenario = nullptr;
    std::string port;
    std::size_t sequence = 0;
    unsigned repetition = 1;
    Phase phase = Phase::source;
    std::vector<long> board_pids;      // emulators this run spawned
    const DatabaseSink* database = nullptr;
    std::chrono::steady_clock::time_point started;
  };

  explicit RunControl(unsigned slots);

  void start(unsigned slot, Job job);  // a run begins on this slot
  void done(unsigned slot);            // ... and has ended
  // A RunObserver for the run on `slot` (forwards every call to `next` too, when given).
  RunObserver& observer(unsigned slot, RunObserver* next = nullptr);

  // On the watcher thread: no run takes another step; the emulators of the runs get SIGTERM
  // (SIGKILL after `grace`) and are reaped. Returns the runs that were in progress.
  std::vector<Job> stop_all(std::chrono::milliseconds grace = std::chrono::milliseconds(1000));
  bool stopped() const;

 private:
  class SlotObserver final : public RunObserver {
   public:
    SlotObserver(RunControl& control, unsigned slot) : control_(control), slot_(slot) {}
    void phase_started(Phase phase) override;
    void board_process(long pid) override;
    void recording(const std::function<void()>& record) override;
    RunObserver* next = nullptr;

   private:
    RunControl& control_;
    unsigned slot_;
  };
  // Waits for the end of the process when stopped (or a signal has arrived). Caller holds `lock`.
  void park_if_stopped(std::unique_lock<std::mutex>& lock);

  mutable std::mutex mutex_;
  std::condition_variable never_;
  bool stopped_ = false;
  std::vector<Job> jobs_;
  std::vector<bool> active_;
  std::vector<std::unique_ptr<SlotObserver>> observers_;
};

}  // namespace rig::core
