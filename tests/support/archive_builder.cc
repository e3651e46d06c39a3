#include "tests/support/archive_builder.h"

#include <archive.h>
#include <archive_entry.h>
#include <sys/stat.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace skinmap::testing {

void write_archive(const std::filesystem::path& path, ArchiveFormat format,
                   const std::vector<ArchiveEntry>& entries) {
  archive* out = archive_write_new();
  if (format == ArchiveFormat::kZip) {
    archive_write_set_format_zip(out);
  } else {
    archive_write_set_format_pax_restricted(out);
    if (format == ArchiveFormat::kTarGz) archive_write_add_filter_gzip(out);
  }
  if (archive_write_open_filename(out, path.c_str()) != ARCHIVE_OK) {
    throw std::runtime_error(std::string("cannot write archive: ") + archive_error_string(out));
  }
  const std::string zeros(1 << 16, '\0');
  for (const ArchiveEntry& e : entries) {
    archive_entry* entry = archive_entry_new();
    archive_entry_set_pathname(entry, e.name.c_str());
    archive_entry_set_perm(entry, 0644);
    std::uint64_t size = 0;
    switch (e.type) {
      case ArchiveEntry::Type::kFile:
        size = e.zero_bytes > 0 ? e.zero_bytes : e.content.size();
        archive_entry_set_filetype(entry, AE_IFREG);
        archive_entry_set_size(entry, static_cast<la_int64_t>(size));
        break;
      case ArchiveEntry::Type::kDirectory:
        archive_entry_set_filetype(entry, AE_IFDIR);
        archive_entry_set_perm(entry, 0755);
        break;
      case ArchiveEntry::Type::kSymlink:
        archive_entry_set_filetype(entry, AE_IFLNK);
        archive_entry_set_symlink(entry, e.link_target.c_str());
        break;
      case ArchiveEntry::Type::kHardlink:
        archive_entry_set_filetype(entry, AE_IFREG);
        archive_entry_set_hardlink(entry, e.link_target.c_str());
        break;
      case ArchiveEntry::Type::kFifo:
        archive_entry_set_filetype(entry, AE_IFIFO);
        break;
    }
    if (archive_write_header(out, entry) != ARCHIVE_OK) {
      const std::string why = archive_error_string(out);
      archive_entry_free(entry);
      throw std::runtime_error("cannot write entry " + e.name + ": " + why);
    }
    if (e.type == ArchiveEntry::Type::kFile) {
      if (e.zero_bytes > 0) {
        for (std::uint64_t left = e.zero_bytes; left > 0;) {
          const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(left, zeros.size()));
          archive_write_data(out, zeros.data(), n);
          left -= n;
        }
      } else {
        archive_write_data(out, e.content.data(), e.content.size());
      }
    }
    archive_entry_free(entry);
  }
  archive_write_close(out);
  archive_write_free(out);
}

std::vector<ArchiveEntry> entries_from_directory(const std::filesystem::path& dir, const std::string& prefix) {
  std::vector<ArchiveEntry> entries;
  for (const auto& item : std::filesystem::recursive_directory_iterator(dir)) {
    if (!item.is_regular_file()) continue;
    std::ifstream in(item.path(), std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    ArchiveEntry entry;
    entry.name = prefix + std::filesystem::relative(item.path(), dir).generic_string();
    entry.content = bytes.str();
    entries.push_back(std::move(entry));
  }
  std::sort(entries.begin(), entries.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  return entries;
}

}  // namespace skinmap::testing
