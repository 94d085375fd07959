// Port locking: a port held by another process is refused as ErrorKind::busy naming the
// holder's PID - the holder being a second real process (a forked rig-like process, and
// util-linux flock(1), which leaves no PID in the file); lock files are unlinked on release;
// keys and file names are normalised and injective; the lock folder is refused when unsafe;
// TtyTransport sets TIOCEXCL (an unprivileged second opener gets EBUSY) and clears it on close.
#include <fcntl.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "drivers/open_transport.hpp"
#include "drivers/port_lock.hpp"
#include "drivers/pty_endpoint.hpp"
#include "drivers/tty_transport.hpp"

using namespace drivers;
namespace fs = std::filesystem;

namespace {

// Sets an environment variable for one scope, restoring the old value (or its absence).
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::optional<std::string>& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value) ::setenv(name, value->c_str(), 1);
    else ::unsetenv(name);
  }
  ~ScopedEnv() {
    if (old_) ::setenv(name_, old_->c_str(), 1);
    else ::unsetenv(name_);
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / fmt::format("rig-lock-test-{}-{}", ::getpid(), name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A second process that takes `key` with PortLock and holds it until told to go (a byte on its
// stdin pipe, or the pipe closing). Reports "locked" (or the error) through a pipe.
class LockHolder {
 public:
  explicit LockHolder(const std::function<bool()>& take) {
    int ready[2], go[2];
    if (::pipe(ready) != 0 || ::pipe(go) != 0) throw std::runtime_error("pipe");
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork");
    if (pid_ == 0) {
      ::close(ready[0]);
      ::close(go[1]);
      const char ok = take() ? 'L' : 'E';
      (void)!::write(ready[1], &ok, 1);
      char c;
      (void)!::read(go[0], &c, 1);  // hold until told (or the parent is gone)
      ::_exit(0);                    // the lock goes with the process (no destructor needed)
    }
    ::close(ready[1]);
    ::close(go[0]);
    go_ = go[1];
    char c = 0;
    locked_ = ::read(ready[0], &c, 1) == 1 && c == 'L';
    ::close(ready[0]);
  }
  ~LockHolder() { finish(); }
  int finish() {
    if (go_ >= 0) {
      (void)!::write(go_, "x", 1);
      ::close(go_);
      go_ = -1;
    }
    int st = 0;
    if (pid_ > 0) ::waitpid(pid_, &st, 0);
    pid_ = -1;
    return st;
  }
  pid_t pid() const { return pid_; }
  bool locked() const { return locked_; }

 private:
  pid_t pid_ = -1;
  int go_ = -1;
  bool locked_ = false;
};

}  // namespace

TEST(PortLock, ASecondProcessHoldingTheLockIsNamedByPid) {
  const std::string key = fmt::format("test/held-by-another-{}", ::getpid());
  LockHolder holder([&] {
    static Expected<PortLock, Error> mine = PortLock::acquire(key, "test-port");  // lives until _exit
    return mine.has_value();
  });
  ASSERT_TRUE(holder.locked());
  auto again = PortLock::acquire(key, "test-port");
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().kind, ErrorKind::busy);
  EXPECT_EQ(again.error().holder_pid, holder.pid());
  // "port X busy, held by PID N (its command line)"; the forked holder runs this test binary.
  EXPECT_NE(again.error().message.find(fmt::format("port test-port busy, held by PID {} (drivers_test_port_lock", holder.pid())),
            std::string::npos)
      << again.error().message;
  EXPECT_EQ(holder.finish(), 0);
  // The holder is gone: the port is free again.
  auto now = PortLock::acquire(key, "test-port");
  ASSERT_TRUE(now) << now.error().message;
  EXPECT_TRUE(now->held());
}

TEST(PortLock, AHolderThatWroteNoPidIsFoundInProcLocks) {
  // util-linux flock(1) locks the same file the way we do but writes nothing into it.
  const std::string key = fmt::format("test/flock-tool-{}", ::getpid());
  auto dir = lock_directory();
  ASSERT_TRUE(dir) << dir.error().message;
  const std::string file = *dir + "/" + lock_file_name(key);
  int ready[2], go[2];
  ASSERT_EQ(::pipe(ready), 0);
  ASSERT_EQ(::pipe(go), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::dup2(go[0], STDIN_FILENO);
    ::dup2(ready[1], STDOUT_FILENO);
    ::close(go[1]);
    ::close(ready[0]);
    ::execlp("flock", "flock", "--exclusive", "--nonblock", file.c_str(), "sh", "-c", "echo locked; read line", nullptr);
    ::_exit(127);
  }
  ::close(go[0]);
  ::close(ready[1]);
  char buf[16] = {};
  ASSERT_GT(::read(ready[0], buf, sizeof buf - 1), 0) << "flock(1) did not start";
  ASSERT_STREQ(buf, "locked\n");
  auto busy = PortLock::acquire(key, "test-port");
  ASSERT_FALSE(busy);
  EXPECT_EQ(busy.error().kind, ErrorKind::busy);
  EXPECT_EQ(busy.error().holder_pid, pid) << busy.error().message;  // the flock process, from /proc/locks
  EXPECT_NE(busy.error().message.find(fmt::format("held by PID {} (flock --exclusive", pid)), std::string::npos)
      << busy.error().message;
  ::close(go[1]);  // sh's read ends, flock exits, the lock is released
  ::close(ready[0]);
  int st = 0;
  ASSERT_EQ(::waitpid(pid, &st, 0), pid);
  auto free_now = PortLock::acquire(key, "test-port");
  EXPECT_TRUE(free_now) << free_now.error().message;
}

TEST(PortLock, TheFileHoldsOurPidAndIsRemovedOnRelease) {
  const std::string key = fmt::format("test/release-{}", ::getpid());
  auto lock = PortLock::acquire(key, "test-port");
  ASSERT_TRUE(lock) << lock.error().message;
  const std::string file = lock->file();
  std::ifstream in(file);
  long pid = 0;
  in >> pid;
  EXPECT_EQ(pid, ::getpid());
  // A second open in this very process is refused too (one transport per port).
  auto twice = PortLock::acquire(key, "test-port");
  ASSERT_FALSE(twice);
  EXPECT_EQ(twice.error().holder_pid, ::getpid());
  EXPECT_NE(twice.error().message.find("this process"), std::string::npos) << twice.error().message;
  PortLock moved = std::move(*lock);
  EXPECT_TRUE(moved.held());
  moved.release();
  EXPECT_FALSE(moved.held());
  EXPECT_FALSE(fs::exists(file)) << "a released lock leaves no file behind";
  moved.release();  // idempotent
}

TEST(PortLock, KeysAreNormalisedAndFileNamesInjective) {
  EXPECT_EQ(network_lock_key("Bench-3.Lab", "04001"), "net/bench-3.lab:4001");
  EXPECT_EQ(network_lock_key("[::1]", "4001"), network_lock_key("::1", "4001"));
  EXPECT_NE(network_lock_key("localhost", "4001"), network_lock_key("127.0.0.1", "4001"));  // documented
  const fs::path dir = temp_dir("keys");
  fs::create_symlink("/dev/null", dir / "by-id-link");
  EXPECT_EQ(device_lock_key((dir / "by-id-link").string()), "tty/dev/null");
  EXPECT_EQ(device_lock_key("/dev/null"), "tty/dev/null");
  EXPECT_EQ(device_lock_key("/dev/no-such-device"), "tty/dev/no-such-device");  // open() reports the rest
  fs::remove_all(dir);
  EXPECT_EQ(lock_file_name("tty/dev/ttyUSB0"), "rig-tty_dev_ttyUSB0.lock");
  EXPECT_EQ(lock_file_name("net/127.0.0.1:4001"), "rig-net_127.0.0.1%3A4001.lock");
  EXPECT_NE(lock_file_name("tty/dev/a_b"), lock_file_name("tty/dev/a/b"));
  EXPECT_NE(lock_file_name("a%2F"), lock_file_name("a/"));
  const std::string long_key(400, 'x');
  const std::string long_name = lock_file_name(long_key);
  EXPECT_LE(long_name.size(), 255u);
  EXPECT_NE(long_name, lock_file_name(long_key + "y"));
}

TEST(PortLock, LockDirectoryComesFromTheEnvironmentAndMustBeSafe) {
  const fs::path base = temp_dir("dirs");
  {
    ScopedEnv lock_dir("RIG_LOCK_DIR", (base / "shared").string());
    auto d = lock_directory();
    ASSERT_TRUE(d) << d.error().message;
    EXPECT_EQ(*d, (base / "shared").string());
    EXPECT_TRUE(fs::is_directory(base / "shared"));
    auto lock = PortLock::acquire("test/in-shared", "p");
    ASSERT_TRUE(lock) << lock.error().message;
    EXPECT_EQ(fs::path(lock->file()).parent_path(), base / "shared");
  }
  ScopedEnv no_override("RIG_LOCK_DIR", std::nullopt);
  {
    ScopedEnv xdg("XDG_RUNTIME_DIR", base.string());
    auto d = lock_directory();
    ASSERT_TRUE(d) << d.error().message;
    EXPECT_EQ(*d, (base / "rig").string());
    EXPECT_EQ(fs::status(base / "rig").permissions() & fs::perms::all, fs::perms::owner_all);  // created 0700
    // Someone made it world-writable: refused, with what to do.
    ::chmod((base / "rig").c_str(), 0777);
    auto unsafe = lock_directory();
    ASSERT_FALSE(unsafe);
    EXPECT_EQ(unsafe.error().kind, ErrorKind::permission);
    EXPECT_NE(unsafe.error().message.find("unsafe lock folder"), std::string::npos) << unsafe.error().message;
    // A symlink planted in its place: refused too.
    fs::remove(base / "rig");
    fs::create_directories(base / "elsewhere");
    fs::create_directory_symlink(base / "elsewhere", base / "rig");
    auto link = lock_directory();
    ASSERT_FALSE(link);
    EXPECT_NE(link.error().message.find("a symlink"), std::string::npos) << link.error().message;
  }
  {
    ScopedEnv xdg("XDG_RUNTIME_DIR", std::nullopt);
    auto d = lock_directory();
    ASSERT_TRUE(d) << d.error().message;
    EXPECT_EQ(*d, fmt::format("/tmp/rig-locks-{}", ::geteuid()));
  }
  fs::remove_all(base);
}

TEST(TtyLock, ASecondProcessOpeningTheSameTtyIsRefusedWithThePid) {
  PtyEndpoint pty;
  ASSERT_TRUE(pty.open());
  LockHolder holder([&] {
    static TtyTransport held(pty.slave_path());
    return held.open().has_value();
  });
  ASSERT_TRUE(holder.locked());
  // Every spelling of that tty is the same port.
  for (const std::string& port : {pty.slave_path(), "pty:" + pty.slave_path()}) {
    auto t = open_transport(port);
    ASSERT_FALSE(t) << port;
    EXPECT_EQ(t.error().kind, ErrorKind::busy) << t.error().message;
    EXPECT_EQ(t.error().holder_pid, holder.pid()) << t.error().message;
    EXPECT_NE(t.error().message.find(fmt::format("port {} busy, held by PID {}", pty.slave_path(), holder.pid())),
              std::string::npos)
        << t.error().message;
  }
  holder.finish();
  auto t = open_transport("pty:" + pty.slave_path());
  EXPECT_TRUE(t) << t.error().message;
}

TEST(TtyLock, TiocexclKeepsOtherOpenersOffAndIsClearedOnClose) {
  PtyEndpoint pty;
  ASSERT_TRUE(pty.open());
  const int watcher = ::open(pty.slave_path().c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC);  // opened before: not affected
  ASSERT_GE(watcher, 0);
  auto exclusive = [&] {
    int on = -1;
    return ::ioctl(watcher, TIOCGEXCL, &on) == 0 ? on : -1;
  };
  EXPECT_EQ(exclusive(), 0);
  TtyTransport tty(pty.slave_path());
  ASSERT_TRUE(tty.open());
  EXPECT_EQ(exclusive(), 1);

  // Another, unprivileged program opening the tty now gets EBUSY (root may override TIOCEXCL,
  // so when the test runs as root the opener drops to nobody first).
  if (::geteuid() == 0) {
    ASSERT_EQ(::chmod(pty.slave_path().c_str(), 0666), 0);
  }
  const pid_t opener = ::fork();
  ASSERT_GE(opener, 0);
  if (opener == 0) {
    if (::geteuid() == 0 && (::setgid(65534) != 0 || ::setuid(65534) != 0)) ::_exit(100);
    const int fd = ::open(pty.slave_path().c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
    ::_exit(fd >= 0 ? 0 : errno == EBUSY ? 1 : 2);
  }
  int st = 0;
  ASSERT_EQ(::waitpid(opener, &st, 0), opener);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 1) << "0 = the open succeeded, 2 = another error, 100 = could not drop privileges";

  tty.close();
  EXPECT_EQ(exclusive(), 0) << "TIOCEXCL must not outlive our close while others hold the tty (the emulator does)";
  ::close(watcher);
}
