// Atomic file writes (include/trg/atomic_file.hpp): a temporary created with O_CREAT | O_EXCL in
// the target's folder, written, fsynced, renamed over the target, the folder fsynced.
#include "trg/atomic_file.hpp"

#include <fcntl.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <streambuf>
#include <vector>

namespace trg::io {

namespace {

std::string errno_text(int err) { return std::strerror(err); }

/// Folder and file name of a path: "a/b/c.png" -> ("a/b", "c.png"), "c.png" -> (".", "c.png").
std::pair<std::string, std::string> split(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return {".", path};
  return {slash == 0 ? std::string(1, '/') : path.substr(0, slash), path.substr(slash + 1)};
}

/// Writes all of data to fd (retrying short writes and EINTR); false with errno set on error.
bool write_all(int fd, const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    if (n == 0) {
      errno = EIO;
      return false;
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

std::string random_suffix() {
  static constexpr char kChars[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
  unsigned char bytes[8];
  std::size_t got = 0;
  while (got < sizeof bytes) {
    const ssize_t n = getrandom(bytes + got, sizeof bytes - got, 0);
    if (n < 0) {
      if (errno == EINTR) continue;
      break;
    }
    got += static_cast<std::size_t>(n);
  }
  if (got < sizeof bytes) {  // no getrandom: pid and a counter (O_EXCL keeps it safe, only less unpredictable)
    static unsigned counter = 0;
    const unsigned long v = static_cast<unsigned long>(::getpid()) * 7919u + ++counter;
    for (std::size_t i = 0; i < sizeof bytes; ++i) bytes[i] = static_cast<unsigned char>(v >> (8 * (i % 4)));
  }
  std::string s;
  for (unsigned char b : bytes) s.push_back(kChars[b % (sizeof kChars - 1)]);
  return s;
}

/// Why `target` cannot be written as a file, or empty. Symlinks at the target are allowed (they
/// are replaced); `existing_mode` gets the permission bits of an existing regular file.
std::string target_problem(const std::string& target, mode_t* existing_mode) {
  if (target.empty()) return "the file name is empty";
  const auto [dir, name] = split(target);
  if (name.empty() || name == "." || name == "..") return "it names a folder, not a file";
  struct stat st;
  if (::lstat(target.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) return "it is a folder";
    if (S_ISREG(st.st_mode)) {
      if (existing_mode) *existing_mode = st.st_mode & 0777;
    } else if (!S_ISLNK(st.st_mode)) {
      return "it exists and is not a regular file (a device, FIFO or socket is never replaced)";
    }
  } else if (errno != ENOENT) {
    return errno_text(errno);
  }
  if (::stat(dir.c_str(), &st) != 0) {
    if (errno == ENOENT || errno == ENOTDIR) return "folder '" + dir + "' does not exist";
    return "folder '" + dir + "': " + errno_text(errno);
  }
  if (!S_ISDIR(st.st_mode)) return "'" + dir + "' is not a folder";
  if (::access(dir.c_str(), W_OK | X_OK) != 0) return "folder '" + dir + "' is not writable (" + errno_text(errno) + ")";
  return {};
}

}  // namespace

// ---- the stream buffer: 64 KB, written to the descriptor when full, on flush and at commit ----

class AtomicFile::Buf : public std::streambuf {
 public:
  explicit Buf(int fd) : fd_(fd), buf_(1 << 16) { setp(buf_.data(), buf_.data() + buf_.size()); }
  /// 0, or the errno of the first failed write.
  int error() const { return err_; }
  bool drain() {
    if (err_) return false;
    const std::size_t n = static_cast<std::size_t>(pptr() - pbase());
    if (n > 0 && !write_all(fd_, pbase(), n)) {
      err_ = errno;
      return false;
    }
    setp(buf_.data(), buf_.data() + buf_.size());
    return true;
  }

 protected:
  int_type overflow(int_type c) override {
    if (!drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    if (n <= epptr() - pptr()) {
      std::memcpy(pptr(), s, static_cast<std::size_t>(n));
      pbump(static_cast<int>(n));
      return n;
    }
    if (!drain()) return 0;
    if (n >= static_cast<std::streamsize>(buf_.size())) {  // large: straight through
      if (!write_all(fd_, s, static_cast<std::size_t>(n))) {
        err_ = errno;
        return 0;
      }
      return n;
    }
    std::memcpy(pptr(), s, static_cast<std::size_t>(n));
    pbump(static_cast<int>(n));
    return n;
  }
  int sync() override { return drain() ? 0 : -1; }

 private:
  int fd_;
  std::vector<char> buf_;
  int err_ = 0;
};

AtomicFile::AtomicFile(std::string target, AtomicFileOptions options) : target_(std::move(target)) {
  mode_t existing = 0;
  bool exists = false;
  {
    mode_t m = 07777;
    const std::string problem = target_problem(target_, &m);
    if (!problem.empty()) throw IoError("cannot write '" + target_ + "': " + problem);
    exists = m != 07777;
    existing = m;
  }
  const auto [dir, name] = split(target_);
  // .NAME.tmp-XXXXXXXX next to the target (NAME shortened so that the whole stays under NAME_MAX)
  const std::string stem = (dir == "/" ? "/" : dir + "/") + "." + name.substr(0, 200) + ".tmp-";
  for (int attempt = 0; attempt < 100 && fd_ < 0; ++attempt) {
    const std::string candidate = stem + (options.temp_suffix ? options.temp_suffix() : random_suffix());
    const int fd = ::open(candidate.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
    if (fd >= 0) {
      fd_ = fd;
      temp_ = candidate;
    } else if (errno != EEXIST && errno != EINTR) {
      throw IoError("cannot write '" + target_ + "': cannot create a temporary file in folder '" + dir +
                    "': " + errno_text(errno));
    }
  }
  if (fd_ < 0)
    throw IoError("cannot write '" + target_ + "': no free temporary name in folder '" + dir + "' after 100 tries");
  if (exists && ::fchmod(fd_, existing) != 0) fail("cannot keep the file's permissions", errno);
  if (options.append && exists) {
    const int in = ::open(target_.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
    if (in < 0) fail("cannot read its current contents to append to them", errno);
    std::vector<char> chunk(1 << 16);
    for (;;) {
      const ssize_t n = ::read(in, chunk.data(), chunk.size());
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        const int err = errno;
        ::close(in);
        fail("cannot read its current contents to append to them", err);
      }
      if (n == 0) break;
      if (!write_all(fd_, chunk.data(), static_cast<std::size_t>(n))) {
        const int err = errno;
        ::close(in);
        fail("copying its current contents failed", err);
      }
    }
    ::close(in);
  }
}

AtomicFile::~AtomicFile() {
  if (!committed_) discard();
}

void AtomicFile::discard() noexcept {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (!temp_.empty()) {
    ::unlink(temp_.c_str());
    temp_.clear();
  }
}

void AtomicFile::fail(const std::string& what, int err) {
  discard();
  throw IoError("cannot write '" + target_ + "': " + what + ": " + errno_text(err));
}

void AtomicFile::flush_stream() {
  if (!buf_) return;
  if (!buf_->drain()) fail("write error", buf_->error());
}

std::ostream& AtomicFile::stream() {
  if (fd_ < 0) throw IoError("cannot write '" + target_ + "': the file is already closed");
  if (!stream_) {
    buf_ = std::make_unique<Buf>(fd_);
    stream_ = std::make_unique<std::ostream>(buf_.get());
  }
  return *stream_;
}

void AtomicFile::write(const void* data, std::size_t size) {
  if (fd_ < 0) throw IoError("cannot write '" + target_ + "': the file is already closed");
  flush_stream();  // what went to stream() first stays first
  if (!write_all(fd_, static_cast<const char*>(data), size)) fail("write error", errno);
}

void AtomicFile::write_at(std::uint64_t offset, const void* data, std::size_t size) {
  if (fd_ < 0) throw IoError("cannot write '" + target_ + "': the file is already closed");
  flush_stream();
  struct stat st {};
  if (::fstat(fd_, &st) != 0) fail("cannot read the written size", errno);
  const std::uint64_t written = static_cast<std::uint64_t>(st.st_size);
  if (offset > written || size > written - offset)  // (offset + size could wrap)
    throw IoError("cannot write '" + target_ + "': internal error: rewriting bytes not written yet");
  const char* p = static_cast<const char*>(data);
  for (std::size_t done = 0; done < size;) {
    const ssize_t n = ::pwrite(fd_, p + done, size - done, static_cast<off_t>(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) fail("write error", n < 0 ? errno : EIO);
    done += static_cast<std::size_t>(n);
  }
}

void AtomicFile::commit() {
  if (committed_) return;
  if (fd_ < 0) throw IoError("cannot write '" + target_ + "': the file was discarded after an error");
  flush_stream();
  if (stream_ && stream_->bad()) fail("write error", buf_->error() ? buf_->error() : EIO);
  if (::fsync(fd_) != 0) fail("fsync failed", errno);
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) fail("closing the file failed", errno);
  if (::rename(temp_.c_str(), target_.c_str()) != 0) fail("cannot move the written file into place", errno);
  temp_.clear();
  committed_ = true;
  // the rename itself is durable once the folder is synced; file systems that cannot sync a
  // folder say EINVAL
  const std::string dir = split(target_).first;
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    const bool ok = ::fsync(dfd) == 0 || errno == EINVAL || errno == EROFS;
    const int err = errno;
    ::close(dfd);
    if (!ok) throw IoError("wrote '" + target_ + "', but syncing its folder failed: " + errno_text(err));
  }
}

void write_file_atomically(const std::string& target, const std::function<void(std::ostream&)>& produce,
                           AtomicFileOptions options) {
  AtomicFile f(target, std::move(options));
  produce(f.stream());
  f.commit();
}

void check_output_path(const std::string& target) {
  const std::string problem = target_problem(target, nullptr);
  if (!problem.empty()) throw IoError("cannot write '" + target + "': " + problem);
}

bool same_file(const std::string& a, const std::string& b) {
  struct stat sa, sb;
  if (a.empty() || b.empty() || ::stat(a.c_str(), &sa) != 0 || ::stat(b.c_str(), &sb) != 0) return false;
  return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

}  // namespace trg::io
