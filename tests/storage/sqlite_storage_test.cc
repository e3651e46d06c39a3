#include "storage/sqlite_storage.h"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include "storage/api_token.h"
#include "storage/embedded_store.h"
#include "storage/sha256.h"
#include "tests/support/temp_dir.h"

namespace skinmap::storage {
namespace {

std::string pragma(const std::filesystem::path& db_path, const char* sql) {
  Database db(db_path);
  Statement st = db.prepare(sql);
  return st.step() ? st.text(0) : "";
}

TEST(EmbeddedStore, OpensAWalDatabaseAndAppliesEveryMigrationOnce) {
  testing::TempDir dir;
  {
    EmbeddedStore store = open_embedded_store(dir.path());
    ASSERT_EQ(store.applied_migrations().size(), schema_migrations().size());
    EXPECT_EQ(store.applied_migrations().front().version, 1);
  }
  EmbeddedStore again = open_embedded_store(dir.path());
  EXPECT_TRUE(again.applied_migrations().empty());
  EXPECT_EQ(pragma(dir / "skinmap.db", "PRAGMA journal_mode"), "wal");
  EXPECT_EQ(again.storage->integrity_check(), "ok");
}

TEST(EmbeddedStore, RefusesADatabaseFromANewerBuild) {
  testing::TempDir dir;
  { open_embedded_store(dir.path()); }
  {
    Database db(dir / "skinmap.db");
    db.exec("INSERT INTO schema_migrations (version, name) VALUES (999, 'from the future')");
  }
  try {
    open_embedded_store(dir.path());
    FAIL() << "a newer schema was accepted";
  } catch (const StorageError& e) {
    EXPECT_NE(std::string(e.what()).find("999"), std::string::npos) << e.what();
  }
}

TEST(SqliteStorage, TokensAreFoundByHashOnlyAndExpire) {
  testing::TempDir dir;
  EmbeddedStore store = open_embedded_store(dir.path());
  const Clinic clinic = store.storage->create_clinic("North");
  const std::string token = generate_api_token();
  ASSERT_TRUE(looks_like_api_token(token));
  store.storage->add_token(clinic.id, hash_api_token(token), "read write", std::nullopt);
  store.storage->add_token(clinic.id, hash_api_token("smk_expired"), "read", "2000-01-01T00:00:00Z");
  const auto grant = store.storage->find_token(hash_api_token(token));
  ASSERT_TRUE(grant);
  EXPECT_EQ(grant->clinic_id, clinic.id);
  EXPECT_FALSE(store.storage->find_token(hash_api_token("smk_expired")));
  EXPECT_FALSE(store.storage->find_token(token));  // the plain token is not what is stored

  Database db(dir / "skinmap.db");
  Statement st = db.prepare("SELECT COUNT(*) FROM api_tokens WHERE token_sha256 = ?");
  st.bind(1, token);
  st.step();
  EXPECT_EQ(st.int64(0), 0);
}

TEST(SqliteStorage, AClinicNeverSeesAnotherClinicsRows) {
  testing::TempDir dir;
  EmbeddedStore store = open_embedded_store(dir.path());
  const Clinic a = store.storage->create_clinic("A");
  const Clinic b = store.storage->create_clinic("B");
  const Patient p = store.storage->create_patient(a.id, "MRN-1");
  const Visit v = store.storage->create_visit(a.id, p.id, "first", std::nullopt);
  EXPECT_TRUE(store.storage->get_patient(a.id, p.id));
  EXPECT_FALSE(store.storage->get_patient(b.id, p.id));
  EXPECT_FALSE(store.storage->get_visit(b.id, v.id));
  EXPECT_TRUE(store.storage->list_patients(b.id).empty());
  EXPECT_THROW(store.storage->create_visit(b.id, p.id, "", std::nullopt), StorageError);
  NewUpload up{v.id, 10, std::string(64, 'a'), "s.tar", std::nullopt};
  EXPECT_THROW(store.storage->create_upload(b.id, up), StorageError);
  // The composite foreign keys refuse a cross-clinic row even from raw SQL.
  Database db(dir / "skinmap.db");
  db.exec("PRAGMA foreign_keys=ON");
  EXPECT_THROW(db.exec("INSERT INTO visits (clinic_id, patient_id, visit_number) VALUES (" + std::to_string(b.id) +
                       ", " + std::to_string(p.id) + ", 9)"),
               StorageError);
}

TEST(SqliteStorage, VisitsAreNumberedPerPatientAndPatientIdsAreUniquePerClinic) {
  testing::TempDir dir;
  EmbeddedStore store = open_embedded_store(dir.path());
  const Clinic a = store.storage->create_clinic("A");
  const Clinic b = store.storage->create_clinic("B");
  const Patient p = store.storage->create_patient(a.id, "MRN-7");
  EXPECT_NO_THROW(store.storage->create_patient(b.id, "MRN-7"));
  try {
    store.storage->create_patient(a.id, "MRN-7");
    FAIL();
  } catch (const StorageError& e) {
    EXPECT_EQ(e.code(), StorageError::Code::kConflict);
  }
  EXPECT_EQ(store.storage->create_visit(a.id, p.id, "", std::nullopt).visit_number, 1);
  EXPECT_EQ(store.storage->create_visit(a.id, p.id, "", "2026-01-02").visit_number, 2);
  EXPECT_EQ(store.storage->list_visits(a.id, p.id).size(), 2u);
}

TEST(SqliteStorage, AnAcceptedUploadBecomesASessionReferringToItsBlob) {
  testing::TempDir dir;
  EmbeddedStore store = open_embedded_store(dir.path());
  const Clinic a = store.storage->create_clinic("A");
  const Patient p = store.storage->create_patient(a.id, "X");
  const Visit v = store.storage->create_visit(a.id, p.id, "", std::nullopt);
  const BlobRef blob = store.blobs->put_bytes("bundle bytes");
  const Upload up = store.storage->create_upload(a.id, {v.id, blob.size, blob.hash, "b.tar", "reconstruct"});
  EXPECT_EQ(up.state, "receiving");
  store.storage->record_upload_progress(up.id, 5);
  EXPECT_EQ(store.storage->get_upload(a.id, up.id)->received_bytes, 5u);
  const SessionRecord s = store.storage->accept_upload(up.id, blob, R"({"frames":3})", 3);
  EXPECT_EQ(s.bundle_hash, blob.hash);
  const Upload done = *store.storage->get_upload(a.id, up.id);
  EXPECT_EQ(done.state, "ready");
  EXPECT_EQ(done.session_id, s.id);
  EXPECT_THROW(store.storage->accept_upload(up.id, blob, "{}", 3), StorageError);  // only once
  EXPECT_EQ(store.storage->list_sessions(a.id, v.id).size(), 1u);
}

TEST(SqliteStorage, AnAcceptedUploadWhoseJobWasNeverQueuedIsListedUntilItHasOne) {
  testing::TempDir dir;
  EmbeddedStore store = open_embedded_store(dir.path());
  const Clinic a = store.storage->create_clinic("A");
  const Patient p = store.storage->create_patient(a.id, "X");
  const Visit v = store.storage->create_visit(a.id, p.id, "", std::nullopt);
  const BlobRef blob = store.blobs->put_bytes("bundle bytes");
  const Upload asked = store.storage->create_upload(a.id, {v.id, blob.size, blob.hash, "a.tar", "reconstruct"});
  const Upload plain = store.storage->create_upload(a.id, {v.id, blob.size, blob.hash, "b.tar", std::nullopt});
  const SessionRecord s = store.storage->accept_upload(asked.id, blob, "{}", 3);
  store.storage->accept_upload(plain.id, blob, "{}", 3);  // asked for no job: never listed
  const auto awaiting = store.storage->sessions_awaiting_job();
  ASSERT_EQ(awaiting.size(), 1u);
  EXPECT_EQ(awaiting[0].session_id, s.id);
  EXPECT_EQ(awaiting[0].clinic_id, a.id);
  EXPECT_EQ(awaiting[0].kind, "reconstruct");
  store.jobs->enqueue(a.id, s.id, "reconstruct", "{}");
  EXPECT_TRUE(store.storage->sessions_awaiting_job().empty());
}

}  // namespace
}  // namespace skinmap::storage
