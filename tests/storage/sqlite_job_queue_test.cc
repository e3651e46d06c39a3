#include "storage/sqlite_job_queue.h"

#include <gtest/gtest.h>

#include <set>
#include <thread>

#include "storage/embedded_store.h"
#include "tests/support/temp_dir.h"

namespace skinmap::storage {
namespace {

struct Fixture {
  testing::TempDir dir;
  EmbeddedStore store = open_embedded_store(dir.path());
  Clinic clinic = store.storage->create_clinic("A");
  SessionRecord session = make_session();

  SessionRecord make_session() {
    const Patient p = store.storage->create_patient(clinic.id, "P");
    const Visit v = store.storage->create_visit(clinic.id, p.id, "", std::nullopt);
    const BlobRef blob = store.blobs->put_bytes("b");
    const Upload up = store.storage->create_upload(clinic.id, {v.id, 1, blob.hash, "", std::nullopt});
    return store.storage->accept_upload(up.id, blob, "{}", 1);
  }
};

TEST(SqliteJobQueue, ClaimsInOrderAndCountsAttempts) {
  Fixture f;
  const Job a = f.store.jobs->enqueue(f.clinic.id, f.session.id, "reconstruct", "{}");
  const Job b = f.store.jobs->enqueue(f.clinic.id, f.session.id, "reconstruct", "{}");
  EXPECT_EQ(a.state, "queued");
  const auto first = f.store.jobs->claim_next();
  ASSERT_TRUE(first);
  EXPECT_EQ(first->id, a.id);
  EXPECT_EQ(first->state, "running");
  EXPECT_EQ(first->attempts, 1);
  EXPECT_EQ(f.store.jobs->claim_next()->id, b.id);
  EXPECT_FALSE(f.store.jobs->claim_next());
}

TEST(SqliteJobQueue, ConcurrentWorkersNeverClaimTheSameJob) {
  Fixture f;
  for (int i = 0; i < 40; ++i) f.store.jobs->enqueue(f.clinic.id, f.session.id, "reconstruct", "{}");
  std::mutex m;
  std::multiset<Id> claimed;
  std::vector<std::thread> workers;
  for (int w = 0; w < 4; ++w) {
    workers.emplace_back([&] {
      while (auto job = f.store.jobs->claim_next()) {
        std::lock_guard lock(m);
        claimed.insert(job->id);
      }
    });
  }
  for (auto& t : workers) t.join();
  EXPECT_EQ(claimed.size(), 40u);
  EXPECT_EQ(std::set<Id>(claimed.begin(), claimed.end()).size(), 40u);
}

TEST(SqliteJobQueue, SuccessRecordsEveryArtifactOnce) {
  Fixture f;
  const Job j = f.store.jobs->enqueue(f.clinic.id, f.session.id, "reconstruct", "{}");
  f.store.jobs->claim_next();
  const BlobRef poses = f.store.blobs->put_bytes("{}");
  f.store.jobs->succeed(j.id, {{"poses", "poses.json", "application/json", poses},
                               {"report", "report.json", "application/json", poses}});
  EXPECT_EQ(f.store.jobs->get(f.clinic.id, j.id)->state, "succeeded");
  EXPECT_EQ(f.store.storage->list_artifacts(f.clinic.id, j.id).size(), 2u);
  EXPECT_THROW(f.store.jobs->succeed(j.id, {{"poses", "poses.json", "application/json", poses}}), StorageError);
  EXPECT_EQ(f.store.storage->list_artifacts(f.clinic.id, j.id).size(), 2u);
}

TEST(SqliteJobQueue, CancelStopsQueuedJobsAtOnceAndFlagsRunningOnes) {
  Fixture f;
  const Job running = f.store.jobs->enqueue(f.clinic.id, f.session.id, "reconstruct", "{}");
  const Job queued = f.store.jobs->enqueue(f.clinic.id, f.session.id, "reconstruct", "{}");
  f.store.jobs->claim_next();
  EXPECT_EQ(f.store.jobs->request_cancel(f.clinic.id, queued.id)->state, "cancelled");
  const Job flagged = *f.store.jobs->request_cancel(f.clinic.id, running.id);
  EXPECT_EQ(flagged.state, "running");
  EXPECT_TRUE(flagged.cancel_requested);
  const Clinic other = f.store.storage->create_clinic("B");
  EXPECT_FALSE(f.store.jobs->request_cancel(other.id, running.id));
  EXPECT_FALSE(f.store.jobs->get(other.id, running.id));
  f.store.jobs->mark_cancelled(running.id);
  const Job retried = *f.store.jobs->retry(f.clinic.id, running.id);
  EXPECT_EQ(retried.state, "queued");
  EXPECT_FALSE(retried.cancel_requested);
  EXPECT_THROW(f.store.jobs->retry(f.clinic.id, running.id), StorageError);  // queued jobs do not retry
}

TEST(SqliteJobQueue, InterruptedJobsAreRequeuedUntilTheirAttemptsRunOut) {
  Fixture f;
  const Job j = f.store.jobs->enqueue(f.clinic.id, f.session.id, "reconstruct", "{}");
  f.store.jobs->claim_next();
  EXPECT_EQ(f.store.jobs->recover_interrupted(2), 1u);
  EXPECT_EQ(f.store.jobs->get(f.clinic.id, j.id)->state, "queued");
  EXPECT_EQ(f.store.jobs->claim_next()->attempts, 2);
  EXPECT_EQ(f.store.jobs->recover_interrupted(2), 0u);
  const Job failed = *f.store.jobs->get(f.clinic.id, j.id);
  EXPECT_EQ(failed.state, "failed");
  EXPECT_NE(failed.error->find("interrupted 2 times"), std::string::npos);
}

TEST(SqliteJobQueue, ReleaseDoesNotCountTheAttempt) {
  Fixture f;
  const Job j = f.store.jobs->enqueue(f.clinic.id, f.session.id, "reconstruct", "{}");
  f.store.jobs->claim_next();
  f.store.jobs->release(j.id);
  const Job back = *f.store.jobs->get(f.clinic.id, j.id);
  EXPECT_EQ(back.state, "queued");
  EXPECT_EQ(back.attempts, 0);
  EXPECT_EQ(f.store.jobs->counts_by_state().at("queued"), 1);
}

}  // namespace
}  // namespace skinmap::storage
