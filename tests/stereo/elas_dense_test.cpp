// ELAS dense-matching kernels: the AVX2 argmin reproduces the SSE2 one (energy and first index).

#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "stereo/elas_dense.h"

namespace rovdepth::stereo::elas {
namespace {

TEST(ElasDense, Avx2ArgminMatchesSse2) {
  if (!__builtin_cpu_supports("avx2")) GTEST_SKIP() << "no AVX2 on this CPU";
  std::mt19937 random(5);
  const int columns = 300;
  std::vector<uint8_t> row_a(columns * kDescriptorBytes), row_b(columns * kDescriptorBytes);
  for (auto& x : row_a) x = static_cast<uint8_t>(random() % 48 + 100);  // many equal SADs
  for (auto& x : row_b) x = static_cast<uint8_t>(random());
  uint8_t descriptor_a[16], descriptor_b[16];
  for (int trial = 0; trial < 400; ++trial) {
    for (auto& x : descriptor_a) x = static_cast<uint8_t>(random() % 48 + 100);
    for (auto& x : descriptor_b) x = static_cast<uint8_t>(random());
    const int count = 1 + static_cast<int>(random() % 40);
    const int u = 200;
    std::vector<int32_t> disparities(count + kArgminPadding), bonus(count + kArgminPadding);
    for (int i = 0; i < count; ++i) {
      disparities[i] = static_cast<int>(random() % 200);
      bonus[i] = -static_cast<int>(random() % 20);
    }
    for (int i = count; i < count + kArgminPadding; ++i) {
      disparities[i] = disparities[count - 1];
      bonus[i] = bonus[count - 1];
    }
    std::vector<int32_t> zeros(count + kArgminPadding, 0);
    const SadSource a{LoadDescriptor(descriptor_a), row_a.data() + u * kDescriptorBytes};
    const SadSource b{LoadDescriptor(descriptor_b), row_b.data() + u * kDescriptorBytes};
    for (const SadSource* second : {static_cast<const SadSource*>(nullptr), &b}) {
      for (const int32_t* prior :
           {static_cast<const int32_t*>(zeros.data()), static_cast<const int32_t*>(bonus.data())}) {
        const Minimum sse2 =
            ArgminSse2(a, second, -kDescriptorBytes, disparities.data(), prior, count);
        const Minimum avx2 =
            ArgminAvx2(a, second, -kDescriptorBytes, disparities.data(), prior, count);
        ASSERT_EQ(sse2.index, avx2.index) << "trial " << trial << " count " << count;
        ASSERT_EQ(sse2.energy, avx2.energy) << "trial " << trial;
        // The first minimum: no earlier candidate has the same energy.
        for (int i = 0; i < sse2.index; ++i) {
          int energy = DescriptorSad(a.descriptor, a.base - kDescriptorBytes * disparities[i]);
          if (second)
            energy += DescriptorSad(b.descriptor, b.base - kDescriptorBytes * disparities[i]);
          energy += prior[i];
          ASSERT_GT(energy, sse2.energy);
        }
      }
    }
  }
}

// Two rows of random descriptors (a: mid-grey, b: anything) and a pair of descriptors drawn
// anew per trial, matched at column 150: both directions stay inside the rows for disparities
// up to 109.
struct RandomRows {
  static constexpr int kColumns = 300;
  std::vector<uint8_t> row_a, row_b;
  uint8_t descriptor_a[16], descriptor_b[16];
  explicit RandomRows(std::mt19937& random)
      : row_a(kColumns * kDescriptorBytes), row_b(kColumns * kDescriptorBytes) {
    for (auto& x : row_a) x = static_cast<uint8_t>(random() % 40 + 100);
    for (auto& x : row_b) x = static_cast<uint8_t>(random());
  }
  void NewDescriptors(std::mt19937& random) {
    for (auto& x : descriptor_a) x = static_cast<uint8_t>(random() % 40 + 100);
    for (auto& x : descriptor_b) x = static_cast<uint8_t>(random());
  }
  SadSource SourceA() const {
    return {LoadDescriptor(descriptor_a), row_a.data() + 150 * kDescriptorBytes};
  }
  SadSource SourceB() const {
    return {LoadDescriptor(descriptor_b), row_b.data() + 150 * kDescriptorBytes};
  }
};

TEST(ElasDense, Avx2RangeArgminMatchesSse2) {
  if (!__builtin_cpu_supports("avx2")) GTEST_SKIP() << "no AVX2 on this CPU";
  std::mt19937 random(8);
  RandomRows rows(random);
  for (int trial = 0; trial < 400; ++trial) {
    rows.NewDescriptors(random);
    const int count = 1 + static_cast<int>(random() % 9);
    const int first = static_cast<int>(random() % 100);
    std::vector<int32_t> bonus(count);
    for (auto& x : bonus) x = -static_cast<int>(random() % 15);
    for (const int direction : {-1, +1}) {
      const SadSource a = rows.SourceA(), b = rows.SourceB();
      for (const SadSource* second : {static_cast<const SadSource*>(nullptr), &b}) {
        std::vector<int32_t> energies_sse2(count), energies_avx2(count);
        const Minimum sse2 =
            RangeArgminSse2(a, second, direction, first, bonus.data(), count, energies_sse2.data());
        const Minimum avx2 =
            RangeArgminAvx2(a, second, direction, first, bonus.data(), count, energies_avx2.data());
        ASSERT_EQ(energies_sse2, energies_avx2);
        ASSERT_EQ(energies_sse2[sse2.index], sse2.energy);
        ASSERT_EQ(sse2.index, avx2.index) << "trial " << trial << " direction " << direction;
        ASSERT_EQ(sse2.energy, avx2.energy) << "trial " << trial;
      }
    }
  }
}

// The 8-lane plane-range kernel: the same minimum and energies as the SSE2 loop over the wanted
// lanes, whatever the pad lanes' descriptors hold.
TEST(ElasDense, EightLaneRangeArgminMatchesSse2) {
  if (!__builtin_cpu_supports("avx2")) GTEST_SKIP() << "no AVX2 on this CPU";
  std::mt19937 random(9);
  RandomRows rows(random);
  for (int trial = 0; trial < 400; ++trial) {
    rows.NewDescriptors(random);
    const int count = 1 + static_cast<int>(random() % kRangeLanes);
    const int first = static_cast<int>(random() % 100);
    std::vector<int32_t> bonus(kRangeLanes, kRangePadBonus);
    // Equal bonuses make ties likely: the lower index must win in both kernels.
    for (int i = 0; i < count; ++i) bonus[i] = -static_cast<int>(random() % 3) * 7;
    for (const int direction : {-1, +1}) {
      const SadSource a = rows.SourceA(), b = rows.SourceB();
      for (const SadSource* second : {static_cast<const SadSource*>(nullptr), &b}) {
        std::vector<int32_t> energies_sse2(count), energies_eight(kRangeLanes);
        const Minimum sse2 =
            RangeArgminSse2(a, second, direction, first, bonus.data(), count, energies_sse2.data());
        const Minimum eight =
            RangeArgminEightAvx2(a, second, direction, first, bonus.data(), energies_eight.data());
        energies_eight.resize(count);
        ASSERT_EQ(energies_sse2, energies_eight) << "trial " << trial;
        ASSERT_EQ(sse2.index, eight.index) << "trial " << trial << " direction " << direction;
        ASSERT_EQ(sse2.energy, eight.energy) << "trial " << trial;
      }
    }
  }
}

}  // namespace
}  // namespace rovdepth::stereo::elas
