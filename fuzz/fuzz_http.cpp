// The HTTP layer of trg serve: raw bytes to a real server on 127.0.0.1 (Beast's request parser,
// our checks of Host/Origin/type/token, the handlers and the static files, all in this process
// so libFuzzer sees their coverage). The server must answer or close, never crash or hang.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>

#include "serve/server.hpp"
#include "trg/trg.hpp"

namespace {
struct Fixture {
  std::unique_ptr<trg::serve::Server> server;
  std::thread thread;
  int port = 0;
  Fixture() {
    trg::ElevationMap m(80, 80, 0.05, 0.0, 4.0);  // 4 m x 4 m, flat with a bump
    for (int r = 0; r < m.rows(); ++r)
      for (int c = 0; c < m.cols(); ++c) m.at(r, c) = (r > 30 && r < 40 && c > 30 && c < 40) ? 0.3f : 0.0f;
    auto service = std::make_shared<trg::service::PlanningService>(m, trg::Params{});
    service->build_from({1, 1});
    trg::serve::ServerOptions o;
    o.port = 0;
    o.max_body_bytes = 1 << 14;  // small, so that seeds within -max_len can pass it
    o.allow_hosts = {"x"};  // the seeds' Host
    o.log = [](const std::string&) {};  // no access log: thousands of requests a second
    o.idle_timeout = o.header_timeout = o.body_timeout = std::chrono::seconds(2);
    // a page to serve, with a symlink out of it (per process: fuzzers may run side by side)
    namespace fs = std::filesystem;
    // folders of earlier runs stopped by a signal (libFuzzer then exits without atexit handlers)
    // whose process is gone
    std::error_code le;
    // (only folders, not symlinks, named exactly trg_fuzz_http_web_<pid> as below)
    for (const auto& e : fs::directory_iterator(fs::temp_directory_path(), le)) {
      const std::string name = e.path().filename().string(), prefix = "trg_fuzz_http_web_";
      if (name.rfind(prefix, 0) != 0 || name.size() > prefix.size() + 9) continue;
      const std::string digits = name.substr(prefix.size());
      if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) continue;
      const long pid = std::stol(digits);
      std::error_code se;
      if (pid <= 0 || std::to_string(pid) != digits || !fs::is_directory(fs::symlink_status(e.path(), se))) continue;
      if (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) fs::remove_all(e.path(), le);
    }
    const fs::path web = fs::temp_directory_path() / ("trg_fuzz_http_web_" + std::to_string(getpid()));
    fs::remove_all(web);
    fs::create_directories(web / "assets");
    std::ofstream(web / "index.html") << "<!doctype html><title>fuzz</title>";
    std::ofstream(web / "assets" / "a.js") << "export {};";
    std::error_code ec;
    fs::create_directory_symlink("/etc", web / "etcdir", ec);
    o.web_dir = web.string();
    // gone when libFuzzer exits (it calls exit(), which runs atexit handlers; a crash or a signal
    // keeps it, and the next run removes it, above)
    static std::string to_remove;
    to_remove = web.string();
    std::atexit([] {
      std::error_code e;
      std::filesystem::remove_all(to_remove, e);
    });
    server = std::make_unique<trg::serve::Server>(service, trg::Params{}, o);
    port = server->bind();
    thread = std::thread([this] { server->listen(); });
  }
};

/// True when a plain GET /api/info on a fresh connection gets an HTTP answer within 10 s.
bool server_answers(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bool ok = false;
  if (fd >= 0 && connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) {
    const char req[] = "GET /api/info HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
    send(fd, req, sizeof req - 1, MSG_NOSIGNAL);
    pollfd p{fd, POLLIN, 0};
    char buf[16] = {};
    ok = poll(&p, 1, 10000) > 0 && recv(fd, buf, sizeof buf, 0) > 0 && std::strncmp(buf, "HTTP/1.1", 8) == 0;
  }
  if (fd >= 0) close(fd);
  return ok;
}

Fixture& fixture() {
  static Fixture* f = new Fixture();  // lives for the process (libFuzzer exits without unwinding)
  return *f;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const int port = fixture().port;
  // Every connection leaves a TIME-WAIT entry for a minute (the server closes first), and
  // thousands of runs a second would soon reuse a (source, destination) pair still in it; so
  // each connection comes from its own loopback source address (127.1.x.y, all loopback).
  static unsigned counter = 0;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  int fd = -1;
  for (int tries = 0;; ++tries) {
    fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) __builtin_trap();
    const unsigned k = counter++;
    sockaddr_in src{};
    src.sin_family = AF_INET;
    src.sin_addr.s_addr = htonl((127u << 24) | (1u << 16) | (((k / 250) % 250) << 8) | (k % 250 + 1));
    bind(fd, reinterpret_cast<sockaddr*>(&src), sizeof src);
    if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) break;
    const int err = errno;
    close(fd);
    if (tries == 20) {  // refused again and again: the server died
      std::fprintf(stderr, "fuzz_http: cannot connect to the server: %s\n", std::strerror(err));
      __builtin_trap();
    }
    usleep(20000);
  }
  std::size_t sent = 0;
  while (sent < size) {
    const ssize_t n = send(fd, data + sent, size - sent, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += static_cast<std::size_t>(n);
  }
  shutdown(fd, SHUT_WR);
  // read the answer until the server closes; the server's own deadlines (2 s) bound this
  char buf[4096];
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 8000) <= 0) {
      // No answer and no close within 8 s. Seen only after tens of thousands of runs, with
      // every server worker idle and the connection gone from the kernel's table: a client-side
      // artefact of many short connections in one process. What matters is that the server
      // still answers; a server that stopped answering is a failure.
      close(fd);
      if (!server_answers(port)) {
        std::fprintf(stderr, "fuzz_http: the server no longer answers\n");
        __builtin_trap();
      }
      return 0;
    }
    if (recv(fd, buf, sizeof buf, 0) <= 0) break;
  }
  close(fd);
  return 0;
}
