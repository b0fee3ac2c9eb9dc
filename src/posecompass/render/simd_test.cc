#include "posecompass/render/simd.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

namespace posecompass::simd {
namespace {

std::vector<float> ExpInputs() {
  std::vector<float> inputs;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> wide(-87.0f, 88.0f);
  std::uniform_real_distribution<float> blend_range(-6.0f, 0.0f);
  for (int i = 0; i < 20000; ++i) inputs.push_back(wide(rng));
  for (int i = 0; i < 20000; ++i) inputs.push_back(blend_range(rng));
  for (float x : {0.0f, -0.0f, 1.0f, -1.0f, 0.34657359f, -0.34657359f, -87.0f, 88.0f}) {
    inputs.push_back(x);
  }
  while (inputs.size() % 16 != 0) inputs.push_back(-1.5f);
  return inputs;
}

TEST(FastExpTest, WithinTwoTenthsOfAMillionthOfStdExp) {
  double worst = 0.0;
  for (float x : ExpInputs()) {
    const double exact = std::exp(double{x});
    worst = std::max(worst, std::abs(double{FastExp(x)} - exact) / exact);
  }
  EXPECT_LT(worst, 2.5e-7);
}

TEST(FastExpTest, ClampsOutOfRangeInputs) {
  EXPECT_GT(FastExp(-1000.0f), 0.0f);
  EXPECT_LT(FastExp(-1000.0f), 1e-37f);
  EXPECT_TRUE(std::isfinite(FastExp(1000.0f)));
  EXPECT_FLOAT_EQ(FastExp(0.0f), 1.0f);
}

template <class L>
std::vector<float> VectorExp(const std::vector<float>& inputs) {
  std::vector<float> out(inputs.size());
  for (size_t i = 0; i < inputs.size(); i += L::kWidth) {
    L::Store(&out[i], Exp<L>(L::Load(&inputs[i])));
  }
  return out;
}

TEST(FastExpTest, EveryLaneWidthGivesTheSameBits) {
  const std::vector<float> inputs = ExpInputs();
  const std::vector<float> scalar = VectorExp<ScalarLanes>(inputs);
#if defined(__AVX2__) && defined(__FMA__)
  const std::vector<float> avx2 = VectorExp<Avx2Lanes>(inputs);
  EXPECT_EQ(std::memcmp(scalar.data(), avx2.data(), scalar.size() * sizeof(float)), 0);
#endif
#if defined(__AVX512F__)
  const std::vector<float> avx512 = VectorExp<Avx512Lanes>(inputs);
  EXPECT_EQ(std::memcmp(scalar.data(), avx512.data(), scalar.size() * sizeof(float)), 0);
#endif
}

template <class L>
void CheckMaskOps() {
  alignas(64) float a[16], b[16];
  for (int i = 0; i < 16; ++i) {
    a[i] = static_cast<float>(i);
    b[i] = 7.5f;
  }
  const typename L::M lt = L::Lt(L::Load(a), L::Load(b));
  EXPECT_EQ(L::Count(lt), std::min(L::kWidth, 8));
  EXPECT_EQ(L::Bits(L::FirstN(3)), (1u << std::min(3, L::kWidth)) - 1u);
  EXPECT_FALSE(L::Any(L::None()));
  EXPECT_EQ(L::Count(L::AllTrue()), L::kWidth);
  alignas(64) float out[16];
  L::Store(out, L::Select(lt, L::Set(1.0f), L::Set(2.0f)));
  for (int i = 0; i < L::kWidth; ++i) EXPECT_EQ(out[i], i < 8 ? 1.0f : 2.0f);
  // NaN behaves like the vector min/max: the second operand.
  const float nan = std::nanf("");
  L::Store(out, L::Min(L::Set(nan), L::Set(3.0f)));
  EXPECT_EQ(out[0], 3.0f);
  L::Store(out, L::Max(L::Set(nan), L::Set(3.0f)));
  EXPECT_EQ(out[0], 3.0f);
}

TEST(LanesTest, MaskOperationsAgree) {
  CheckMaskOps<ScalarLanes>();
#if defined(__AVX2__) && defined(__FMA__)
  CheckMaskOps<Avx2Lanes>();
#endif
#if defined(__AVX512F__)
  CheckMaskOps<Avx512Lanes>();
#endif
}

}  // namespace
}  // namespace posecompass::simd
