// Camera effects: deterministic per frame, and each effect as documented.
#include "posecompass/synth/camera_effects.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

CameraEffects Only(double exposure, double blur, double noise) {
  CameraEffects effects;
  effects.exposure_sigma = exposure;
  effects.blur_sigma_px = blur;
  effects.noise_sigma = noise;
  return effects;
}

TEST(CameraEffects, ChangeTheFrameDeterministically) {
  Image render(16, 12, 3, 0.5f);
  for (int x = 0; x < 16; ++x) render.at(x, 6, 0) = 1.0f;
  const CameraEffects effects;
  const Image a = CaptureFrame(render, effects, 1, 5);
  EXPECT_EQ(a.data, CaptureFrame(render, effects, 1, 5).data);
  EXPECT_NE(a.data, CaptureFrame(render, effects, 1, 6).data);
  EXPECT_NE(a.data, render.data);
  CameraEffects none;
  none.exposure_sigma = none.blur_sigma_px = none.noise_sigma = 0.0;
  EXPECT_EQ(CaptureFrame(render, none, 1, 5).data, render.data);
}

TEST(CameraEffects, ExposureIsOneGainPerFrame) {
  Image render(8, 8, 3);
  for (size_t i = 0; i < render.data.size(); ++i) render.data[i] = 0.1f + 0.002f * i;
  const Image frame = CaptureFrame(render, Only(0.2, 0, 0), 3, 1);
  const double gain = frame.data[0] / render.data[0];
  EXPECT_NE(gain, 1.0);
  for (size_t i = 0; i < render.data.size(); ++i) {
    EXPECT_NEAR(frame.data[i], std::min(1.0, gain * render.data[i]), 1e-6);
  }
}

TEST(CameraEffects, NoiseHasTheGivenStandardDeviation) {
  const Image render(64, 64, 3, 0.5f);
  const Image frame = CaptureFrame(render, Only(0, 0, 0.05), 2, 0);
  const double mean = std::accumulate(frame.data.begin(), frame.data.end(), 0.0) /
                      static_cast<double>(frame.data.size());
  double variance = 0;
  for (float value : frame.data) variance += (value - mean) * (value - mean);
  variance /= static_cast<double>(frame.data.size());
  EXPECT_NEAR(mean, 0.5, 0.003);
  EXPECT_NEAR(std::sqrt(variance), 0.05, 0.003);
}

TEST(CameraEffects, BlurKeepsFlatImagesAndSpreadsAnImpulse) {
  const Image flat(9, 7, 3, 0.25f);
  for (float value : GaussianBlur(flat, 1.3).data) EXPECT_NEAR(value, 0.25f, 1e-6);
  Image impulse(15, 15, 1);
  impulse.at(7, 7) = 1.0f;
  const Image spread = GaussianBlur(impulse, 1.0);
  EXPECT_NEAR(std::accumulate(spread.data.begin(), spread.data.end(), 0.0), 1.0, 1e-5);
  EXPECT_LT(spread.at(7, 7), 0.2f);
  EXPECT_FLOAT_EQ(spread.at(6, 7), spread.at(8, 7));
  EXPECT_FLOAT_EQ(spread.at(7, 6), spread.at(6, 7));
  EXPECT_EQ(spread.at(2, 7), 0.0f);  // beyond the kernel radius ceil(3 sigma) = 3
}

TEST(CameraEffects, NegativeValuesAreRejected) {
  EXPECT_NO_THROW(Only(0, 0, 0).Check());
  EXPECT_THROW(Only(-0.1, 0, 0).Check(), InputError);
  EXPECT_THROW(Only(0, -1, 0).Check(), InputError);
  EXPECT_THROW(Only(0, 0, -0.01).Check(), InputError);
}

}  // namespace
}  // namespace posecompass
