// The project's named synthetic scenes (world z up, metres), each a
// SyntheticScene that gives its splat (MakeGaussians) and its exact views
// (RayCastView).
#pragma once

#include <cstdint>

#include "posecompass/synth/synthetic_scene.h"

namespace posecompass {

// The demo's room (DESIGN §8), [-3, 3] x [-3, 3] x [0, 2.8]: a noise-textured
// wall (y = 3), a tiled wall (y = -3), a plain wall (x = 3), a coarse-noise
// wall (x = -3), a tiled floor, a plain ceiling, and three objects: a
// noise-textured box, a plain blue box and a striped cabinet. The seed picks
// the noise.
SyntheticScene DemoRoom(uint64_t seed);

// The pipeline tests' room, [-2.5, 2.5] x [-2.5, 2.5] x [0, 3]: walls, floor
// and ceiling each a noise texture of its own tint (features of 0.25 m).
SyntheticScene NoiseRoom(uint64_t seed);

// The regressor tests' colour-coded room, [-4, 4] x [-3, 3] x [-4, 4]: each
// face its own tint plus smooth sinusoids of the 3D point, so the pose can be
// learnt from a small image.
SyntheticScene ColourCodedRoom();

}  // namespace posecompass
