#include "server/session/sample_intake.h"

#include <gtest/gtest.h>

#include "tests/support/sample_batches.h"

namespace posewatch {
namespace {

using testing::Chest;

// Admits BATCH and remembers what it took, as the session does once stored.
Admission AdmitAndStore(SampleIntake* intake, StoredSamples* stored,
                        const wire::SampleBatch& batch) {
  wire::SampleBatch fresh;
  Admission a = intake->Admit(batch, *stored, &fresh);
  for (const wire::SensorSample& s : fresh.samples()) stored->Remember(s);
  return a;
}

TEST(SampleIntake, AResendIsADuplicateAndAChangedOneAConflict) {
  SampleIntake intake;
  StoredSamples stored;
  ASSERT_TRUE(AdmitAndStore(&intake, &stored, Chest(1, 10)));

  Admission resend = AdmitAndStore(&intake, &stored, Chest(5, 10));
  ASSERT_TRUE(resend) << resend.why;
  EXPECT_EQ(resend.duplicates, 6u);
  EXPECT_EQ(intake.sequence(static_cast<int>(SensorSite::kChest)), 14u);

  wire::SampleBatch fresh;
  const Admission other = intake.Admit(Chest(12, 5, 3.0f), stored, &fresh);
  EXPECT_EQ(other.refusal, Admission::Refusal::kConflict);
  EXPECT_NE(other.why.find("chest, sequence 12"), std::string::npos) << other.why;
  EXPECT_EQ(fresh.samples_size(), 0);  // nothing of the batch, new or not
  EXPECT_EQ(intake.sequence(static_cast<int>(SensorSite::kChest)), 14u);
  EXPECT_TRUE(AdmitAndStore(&intake, &stored, Chest(15, 1)));
}

TEST(SampleIntake, OnlyTheNewestSamplesCanBeCompared) {
  SampleIntake intake;
  StoredSamples stored;
  const int n = static_cast<int>(StoredSamples::kWindow) + 10;
  ASSERT_TRUE(AdmitAndStore(&intake, &stored, Chest(1, n)));
  // Outside the window: taken for a resend, as before fingerprints.
  Admission old = AdmitAndStore(&intake, &stored, Chest(1, 5, 3.0f));
  ASSERT_TRUE(old) << old.why;
  EXPECT_EQ(old.duplicates, 5u);
  EXPECT_EQ(AdmitAndStore(&intake, &stored, Chest(n, 1, 3.0f)).refusal,
            Admission::Refusal::kConflict);
  stored.Clear();  // another run: its sequences start again
  EXPECT_TRUE(AdmitAndStore(&intake, &stored, Chest(n, 1, 3.0f)));
}

TEST(SampleIntake, InvalidSamplesAreRefusedAsInvalid) {
  SampleIntake intake;
  StoredSamples stored;
  wire::SampleBatch fresh;
  const Admission jump = intake.Admit(Chest(3, 1), stored, &fresh);
  EXPECT_EQ(jump.refusal, Admission::Refusal::kInvalid);
  EXPECT_NE(jump.why.find("sequence jumps"), std::string::npos) << jump.why;
}

}  // namespace
}  // namespace posewatch
