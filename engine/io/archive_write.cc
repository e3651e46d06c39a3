#include "engine/io/archive_write.h"

#include <archive.h>
#include <archive_entry.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <fstream>
#include <memory>
#include <vector>

#include "engine/core/error.h"

namespace skinmap {
namespace fs = std::filesystem;
namespace {

struct ArchiveWriterCloser {
  void operator()(archive* a) const { archive_write_free(a); }
};

bool ends_with(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() && text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

BundleArchiveFormat archive_format_for(const fs::path& archive) {
  const std::string name = archive.filename().string();
  if (ends_with(name, ".tar.gz") || ends_with(name, ".tgz")) return BundleArchiveFormat::kTarGz;
  if (ends_with(name, ".tar")) return BundleArchiveFormat::kTar;
  if (ends_with(name, ".zip")) return BundleArchiveFormat::kZip;
  throw Error(ErrorKind::kInvalidArgument, "choose archive format", archive.string(),
              "the name must end in .tar, .tar.gz, .tgz or .zip");
}

void write_bundle_archive(const fs::path& session_dir, const fs::path& archive_path, BundleArchiveFormat format) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(session_dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    const auto status = it->symlink_status();
    if (fs::is_directory(status)) continue;
    if (!fs::is_regular_file(status)) {
      throw Error(ErrorKind::kInvalidArgument, "pack session", it->path().string(),
                  "only regular files can go into a bundle (found a link or special file)");
    }
    files.push_back(fs::relative(it->path(), session_dir));
  }
  if (ec) throw Error(ErrorKind::kIo, "list session folder", session_dir.string(), ec.message());
  std::sort(files.begin(), files.end());

  const fs::path temporary = archive_path.string() + ".partial";
  std::unique_ptr<archive, ArchiveWriterCloser> out(archive_write_new());
  if (format == BundleArchiveFormat::kZip) {
    archive_write_set_format_zip(out.get());
  } else {
    archive_write_set_format_pax_restricted(out.get());
    if (format == BundleArchiveFormat::kTarGz) archive_write_add_filter_gzip(out.get());
  }
  if (archive_write_open_filename(out.get(), temporary.c_str()) != ARCHIVE_OK) {
    throw Error(ErrorKind::kIo, "create archive", temporary.string(), archive_error_string(out.get()));
  }
  std::array<char, 1 << 16> buffer{};
  for (const fs::path& relative : files) {
    const fs::path source = session_dir / relative;
    std::unique_ptr<archive_entry, decltype(&archive_entry_free)> entry(archive_entry_new(), archive_entry_free);
    archive_entry_set_pathname(entry.get(), relative.generic_string().c_str());
    archive_entry_set_filetype(entry.get(), AE_IFREG);
    archive_entry_set_perm(entry.get(), 0644);
    archive_entry_set_size(entry.get(), static_cast<la_int64_t>(fs::file_size(source)));
    std::ifstream in(source, std::ios::binary);
    bool ok = in && archive_write_header(out.get(), entry.get()) == ARCHIVE_OK;
    while (ok && in) {
      in.read(buffer.data(), buffer.size());
      const auto n = in.gcount();
      if (n > 0 && archive_write_data(out.get(), buffer.data(), static_cast<std::size_t>(n)) != n) ok = false;
    }
    if (!ok) {
      const std::string why = archive_error_string(out.get()) ? archive_error_string(out.get()) : "read failed";
      out.reset();
      fs::remove(temporary, ec);
      throw Error(ErrorKind::kIo, "add file to archive", source.string(), why);
    }
  }
  if (archive_write_close(out.get()) != ARCHIVE_OK) {
    const std::string why = archive_error_string(out.get());
    out.reset();
    fs::remove(temporary, ec);
    throw Error(ErrorKind::kIo, "finish archive", archive_path.string(), why);
  }
  out.reset();
  fs::rename(temporary, archive_path, ec);
  if (ec) throw Error(ErrorKind::kIo, "move archive into place", archive_path.string(), ec.message());
}

}  // namespace skinmap
