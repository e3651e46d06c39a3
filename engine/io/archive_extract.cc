#include "engine/io/archive_extract.h"

#include <archive.h>
#include <archive_entry.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <vector>

#include "engine/core/error.h"
#include "engine/core/file_util.h"

namespace skinmap {
namespace fs = std::filesystem;
namespace {

struct ArchiveCloser {
  void operator()(archive* a) const { archive_read_free(a); }
};
using ArchivePtr = std::unique_ptr<archive, ArchiveCloser>;

// Entry names as archives write them: "./session.json", "bundle/", "a//b".
std::string normalise_entry_name(std::string name) {
  while (name.rfind("./", 0) == 0) name.erase(0, 2);
  std::string out;
  for (char c : name) {
    if (c == '/' && !out.empty() && out.back() == '/') continue;
    out += c;
  }
  while (!out.empty() && out.back() == '/') out.pop_back();
  return out;
}

struct PendingLink {
  std::string name;    // normalised entry path
  std::string target;  // normalised path inside the bundle it refers to
  bool symbolic = true;
};

// Resolves a symlink target written in the archive relative to the link's folder;
// empty when it leaves the bundle.
std::string resolve_link_target(const std::string& link_name, const std::string& target, bool symbolic) {
  if (target.empty() || target.front() == '/') return {};
  // Hard link targets are archive paths; symlink targets are relative to the link.
  const fs::path base = symbolic ? fs::path(link_name).parent_path() : fs::path();
  const fs::path joined = (base / target).lexically_normal();
  const std::string text = normalise_entry_name(joined.generic_string());
  if (text.empty() || text == "." || text == ".." || text.rfind("../", 0) == 0) return {};
  return text;
}

class Extractor {
 public:
  Extractor(const fs::path& archive_path, const fs::path& destination, const BundleLimits& limits,
            Progress& progress)
      : archive_path_(archive_path), destination_(destination), limits_(limits), progress_(progress) {
    std::error_code ec;
    archive_bytes_ = fs::file_size(archive_path, ec);
    location_ = archive_path.filename().string();
  }

  ExtractionSummary run() {
    ArchivePtr reader(archive_read_new());
    archive_read_support_filter_gzip(reader.get());
    archive_read_support_format_tar(reader.get());
    archive_read_support_format_gnutar(reader.get());
    archive_read_support_format_zip(reader.get());
    if (archive_read_open_filename(reader.get(), archive_path_.c_str(), 1 << 16) != ARCHIVE_OK) {
      summary_.problems.add(location_, std::string("cannot open as a .tar, .tar.gz or .zip archive: ") +
                                           archive_error_string(reader.get()));
      return std::move(summary_);
    }
    progress_.begin("extract bundle", static_cast<std::int64_t>(archive_bytes_));
    archive_entry* entry = nullptr;
    while (true) {
      const int status = archive_read_next_header(reader.get(), &entry);
      if (status == ARCHIVE_EOF) break;
      if (status < ARCHIVE_WARN) {
        summary_.problems.add(location_, std::string("the archive is corrupt or truncated: ") +
                                             archive_error_string(reader.get()));
        break;
      }
      progress_.check_cancelled();
      if (++summary_.entries > limits_.max_entries) {
        stop_at_limit(location_, "it has more than " + std::to_string(limits_.max_entries) +
                                     " entries (limit max_entries)");
        break;
      }
      if (!handle_entry(reader.get(), entry)) break;
      const la_int64_t position = archive_filter_bytes(reader.get(), -1);
      if (position > 0) {
        progress_.advance(position - static_cast<la_int64_t>(last_position_));
        last_position_ = static_cast<std::uint64_t>(position);
      }
    }
    if (!summary_.stopped_at_limit) materialise_links();
    progress_.end();
    return std::move(summary_);
  }

 private:
  void stop_at_limit(const std::string& where, const std::string& why) {
    summary_.problems.add(where, why);
    summary_.stopped_at_limit = true;
  }

  std::string where(const std::string& entry_name) const { return "archive:" + entry_name; }

  // Returns false when extraction must stop.
  bool handle_entry(archive* reader, archive_entry* entry) {
    const char* raw_name = archive_entry_pathname(entry);
    const std::string shown = raw_name != nullptr ? raw_name : "";
    const std::string unsafe = unsafe_relative_path_reason(shown);
    if (!unsafe.empty()) {
      summary_.problems.add(where(shown), "refused: " + unsafe);
      return true;
    }
    const std::string name = normalise_entry_name(shown);
    if (name.empty()) return true;  // the archive's own "./" entry
    const bool is_dir = archive_entry_filetype(entry) == AE_IFDIR;
    if (!is_dir && !seen_.insert(name).second) {
      summary_.problems.add(where(name), "refused: duplicate entry (an earlier entry has the same path)");
      return true;
    }
    if (const char* hard = archive_entry_hardlink(entry)) {
      return queue_link(name, hard, false);
    }
    switch (archive_entry_filetype(entry)) {
      case AE_IFDIR: {
        std::error_code ec;
        fs::create_directories(destination_ / name, ec);
        if (ec) summary_.problems.add(where(name), "cannot create folder: " + ec.message());
        return true;
      }
      case AE_IFLNK: {
        const char* target = archive_entry_symlink(entry);
        return queue_link(name, target != nullptr ? target : "", true);
      }
      case AE_IFREG: return write_file(reader, entry, name);
      default:
        summary_.problems.add(where(name), "refused: not a regular file, folder or link (device, FIFO or socket)");
        return true;
    }
  }

  bool queue_link(const std::string& name, const std::string& target, bool symbolic) {
    const std::string resolved = resolve_link_target(name, target, symbolic);
    if (resolved.empty()) {
      summary_.problems.add(where(name), std::string("refused: ") + (symbolic ? "symlink" : "hard link") +
                                             " to '" + target + "' points outside the bundle");
      return true;
    }
    links_.push_back(PendingLink{name, resolved, symbolic});
    return true;
  }

  bool write_file(archive* reader, archive_entry* entry, const std::string& name) {
    if (archive_entry_size_is_set(entry) &&
        static_cast<std::uint64_t>(archive_entry_size(entry)) > limits_.max_entry_bytes) {
      stop_at_limit(where(name), "refused: declares " + std::to_string(archive_entry_size(entry)) +
                                     " bytes, more than max_entry_bytes " + std::to_string(limits_.max_entry_bytes));
      return false;
    }
    const fs::path target = destination_ / name;
    std::error_code ec;
    fs::create_directories(target.parent_path(), ec);
    if (ec) {
      summary_.problems.add(where(name), "cannot create its folder: " + ec.message());
      return true;
    }
    // O_EXCL|O_NOFOLLOW: nothing in the fresh tree is a link, and nothing is overwritten.
    const int fd = ::open(target.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd < 0) {
      summary_.problems.add(where(name), std::string("cannot create file: ") + std::strerror(errno));
      return true;
    }
    std::uint64_t entry_bytes = 0;
    std::array<char, 1 << 16> buffer{};
    bool ok = true;
    while (true) {
      const la_ssize_t n = archive_read_data(reader, buffer.data(), buffer.size());
      if (n == 0) break;
      if (n < 0) {
        summary_.problems.add(where(name), std::string("cannot inflate: ") + archive_error_string(reader));
        ok = false;
        break;
      }
      entry_bytes += static_cast<std::uint64_t>(n);
      summary_.bytes_written += static_cast<std::uint64_t>(n);
      if (entry_bytes > limits_.max_entry_bytes) {
        stop_at_limit(where(name), "refused: inflates to more than max_entry_bytes " +
                                       std::to_string(limits_.max_entry_bytes));
        ok = false;
        break;
      }
      if (summary_.bytes_written > limits_.max_total_bytes) {
        stop_at_limit(where(name), "refused: the bundle inflates to more than max_total_bytes " +
                                       std::to_string(limits_.max_total_bytes));
        ok = false;
        break;
      }
      if (limits_.max_compression_ratio > 0.0 &&
          static_cast<double>(summary_.bytes_written) >
              limits_.max_compression_ratio * static_cast<double>(archive_bytes_) + double(1 << 20)) {
        stop_at_limit(where(name), "refused: the bundle inflates more than " +
                                       std::to_string(static_cast<int>(limits_.max_compression_ratio)) +
                                       " times its archive size (limit max_compression_ratio)");
        ok = false;
        break;
      }
      if (::write(fd, buffer.data(), static_cast<std::size_t>(n)) != n) {
        summary_.problems.add(where(name), std::string("cannot write file: ") + std::strerror(errno));
        ok = false;
        break;
      }
    }
    ::close(fd);
    if (!ok) fs::remove(target, ec);
    return !summary_.stopped_at_limit;
  }

  // Replaces links with copies of what they point to, following chains of links.
  void materialise_links() {
    std::map<std::string, std::string> link_target;
    for (const auto& link : links_) link_target[link.name] = link.target;
    for (const auto& link : links_) {
      std::string target = link.target;
      int hops = 0;
      while (link_target.count(target) != 0 && hops++ < 16) target = link_target[target];
      const fs::path source = destination_ / target;
      std::error_code ec;
      if (hops > 16 || !fs::is_regular_file(fs::symlink_status(source, ec))) {
        summary_.problems.add(where(link.name), "refused: link to '" + link.target +
                                                    "' does not lead to a file in the bundle");
        continue;
      }
      fs::create_directories((destination_ / link.name).parent_path(), ec);
      fs::copy_file(source, destination_ / link.name, ec);
      if (ec) summary_.problems.add(where(link.name), "cannot copy link target: " + ec.message());
    }
  }

  fs::path archive_path_;
  fs::path destination_;
  const BundleLimits& limits_;
  Progress& progress_;
  std::string location_;
  std::uint64_t archive_bytes_ = 0;
  std::uint64_t last_position_ = 0;
  std::set<std::string> seen_;
  std::vector<PendingLink> links_;
  ExtractionSummary summary_;
};

}  // namespace

bool looks_like_archive(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::array<unsigned char, 512> head{};
  in.read(reinterpret_cast<char*>(head.data()), head.size());
  const auto got = in.gcount();
  if (got >= 2 && head[0] == 0x1f && head[1] == 0x8b) return true;                      // gzip
  if (got >= 4 && head[0] == 'P' && head[1] == 'K' && (head[2] == 3 || head[2] == 5)) return true;  // zip
  return got >= 262 && std::memcmp(&head[257], "ustar", 5) == 0;                        // tar
}

ExtractionSummary extract_archive(const fs::path& archive, const fs::path& destination,
                                  const BundleLimits& limits, Progress& progress) {
  const std::string bad_limits = limits.check();
  if (!bad_limits.empty()) throw Error(ErrorKind::kInvalidArgument, "extract bundle", "limits", bad_limits);
  std::error_code ec;
  if (!fs::is_directory(destination, ec) || !fs::is_empty(destination, ec)) {
    throw Error(ErrorKind::kInvalidArgument, "extract bundle", destination.string(),
                "the destination must be an existing empty folder");
  }
  return Extractor(archive, destination, limits, progress).run();
}

}  // namespace skinmap
