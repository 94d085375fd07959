#include "reports/chromium.hpp"

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <fcntl.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/core.h>

#include "rig/support/output_file.hpp"

namespace fs = std::filesystem;

namespace rig::reports {

namespace {

bool is_executable(const fs::path& p) { return ::access(p.c_str(), X_OK) == 0 && fs::is_regular_file(p); }

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A fresh directory under the temp dir, removed on destruction.
struct TempDir {
  fs::path path;
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "rig-chromium-XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) throw std::runtime_error(fmt::format("mkdtemp: {}", std::strerror(errno)));
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

}  // namespace

std::optional<std::string> find_chromium() {
  if (const char* env = std::getenv("RIG_CHROMIUM"); env && *env) {
    if (is_executable(env)) return std::string(env);
    return std::nullopt;
  }
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "/usr/bin:/bin";
  for (const char* name : {"chromium", "chromium-browser", "google-chrome"}) {
    std::stringstream ss(dirs);
    std::string dir;
    while (std::getline(ss, dir, ':')) {
      if (dir.empty()) continue;
      const fs::path p = fs::path(dir) / name;
      if (is_executable(p)) return p.string();
    }
  }
  return std::nullopt;
}

std::string file_url(const std::string& path) {
  const std::string abs = fs::absolute(path).lexically_normal().string();
  std::string url = "file://";
  for (unsigned char c : abs) {
    if (std::isalnum(c) || c == '/' || c == '-' || c == '_' || c == '.' || c == '~') url += static_cast<char>(c);
    else url += fmt::format("%{:02X}", c);
  }
  return url;
}

ChromiumResult run_chromium(const std::string& exe, const std::vector<std::string>& args, const std::string& url,
                            int timeout_s) {
  TempDir profile;
  const fs::path out_file = profile.path / "stdout.txt", err_file = profile.path / "stderr.txt";
  std::vector<std::string> argv = {exe,
                                   "--headless",
                                   "--no-sandbox",
                                   "--disable-gpu",
                                   "--disable-quic",
                                   "--no-first-run",
                                   "--no-default-browser-check",
                                   "--disable-background-networking",
                                   "--disable-component-update",
                                   "--disable-sync",
                                   "--disable-extensions",
                                   "--disable-dev-shm-usage",
                                   "--user-data-dir=" + (profile.path / "profile").string()};
  argv.insert(argv.end(), args.begin(), args.end());
  argv.push_back(url);
  std::vector<char*> cargv;
  for (auto& a : argv) cargv.push_back(a.data());
  cargv.push_back(nullptr);

  ChromiumResult result;
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(fmt::format("fork: {}", std::strerror(errno)));
  if (pid == 0) {
    ::setpgid(0, 0);  // its own group, so a timeout can kill the browser's helpers too
    const int fo = ::open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    const int fe = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    const int fi = ::open("/dev/null", O_RDONLY);
    if (fo >= 0) ::dup2(fo, 1);
    if (fe >= 0) ::dup2(fe, 2);
    if (fi >= 0) ::dup2(fi, 0);
    ::execv(cargv[0], cargv.data());
    ::_exit(127);
  }
  ::setpgid(pid, pid);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(timeout_s);
  int status = 0;
  for (;;) {
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) break;
    if (r < 0 && errno != EINTR) break;
    if (std::chrono::steady_clock::now() > deadline) {
      result.timed_out = true;
      ::kill(-pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  // Helpers left behind by the browser (same group) must not outlive the call.
  ::kill(-pid, SIGKILL);
  if (!result.timed_out && WIFEXITED(status)) result.exit_code = WEXITSTATUS(status);
  result.stdout_text = slurp(out_file);
  result.stderr_text = slurp(err_file);
  return result;
}

namespace {

std::string require_chromium() {
  auto exe = find_chromium();
  if (!exe)
    throw std::runtime_error(
        "headless Chromium not found (install Debian's `chromium` package, scripts/setup.sh does, or set "
        "RIG_CHROMIUM to its path)");
  return *exe;
}

void check_output(const ChromiumResult& r, const std::string& what, const std::string& out, int timeout_s) {
  if (r.timed_out) throw std::runtime_error(fmt::format("chromium timed out after {} s rendering {}", timeout_s, what));
  std::error_code ec;
  if (r.exit_code != 0 || !fs::exists(out, ec) || fs::file_size(out, ec) == 0) {
    std::string tail = r.stderr_text.size() > 800 ? r.stderr_text.substr(r.stderr_text.size() - 800) : r.stderr_text;
    throw std::runtime_error(fmt::format("chromium failed rendering {} (exit {}): {}", what, r.exit_code, tail));
  }
}

}  // namespace

// Chromium writes to a temporary file beside the destination (rig::AtomicOutput), renamed into
// place only when it produced a non-empty file: a failed or timed-out render leaves an existing
// PDF or PNG as it was, and the destination never exists half-written.
void render_pdf(const std::string& html_path, const std::string& pdf_path, int timeout_s) {
  const std::string exe = require_chromium();
  rig::AtomicOutput out("--pdf", pdf_path);
  const std::string temp = fs::absolute(out.temp_path()).string();
  const auto r = run_chromium(exe, {"--no-pdf-header-footer", "--print-to-pdf=" + temp}, file_url(html_path), timeout_s);
  check_output(r, pdf_path, temp, timeout_s);
  out.commit();
}

std::string render_screenshot(const std::string& html_path, const std::string& png_path, int width_px, int height_px,
                              int timeout_s) {
  const std::string exe = require_chromium();
  rig::AtomicOutput out("screenshot", png_path);
  const std::string temp = fs::absolute(out.temp_path()).string();
  const auto r = run_chromium(exe,
                              {"--hide-scrollbars", "--enable-logging=stderr", "--v=0",
                               fmt::format("--window-size={},{}", width_px, height_px), "--screenshot=" + temp},
                              file_url(html_path), timeout_s);
  check_output(r, png_path, temp, timeout_s);
  out.commit();
  return r.stderr_text;
}

}  // namespace rig::reports
