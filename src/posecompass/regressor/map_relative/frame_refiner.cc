#include "posecompass/regressor/map_relative/frame_refiner.h"

#include <numeric>
#include <utility>

#include "posecompass/util/error.h"

namespace posecompass::internal {
namespace {

// The set of `frames`: by name, or by pixels where the refiner's frames came
// from a file of before the names (and stay told that way when refitted).
FrameSet SetOf(const ImageCache& frames, bool by_pixels) {
  return by_pixels ? FrameSet::OfPixels(frames.pixels.data(),
                                        static_cast<int64_t>(frames.size()),
                                        frames.width,
                                        frames.height)
                   : FrameSet::Of(frames);
}

}  // namespace

void FrameRefiner::Fit(const ImageCache& images,
                       const std::vector<CoordinateMap>& fine_targets,
                       const std::vector<Pose>& poses,
                       const Intrinsics& camera,
                       const FrameRefineOptions& options,
                       std::vector<CoordinateMap>* maps) {
  const bool by_pixels = kept_.by_pixels();
  frames_ = FrameMatcher::Build(images, fine_targets, poses);
  // Every frame refined against the others.
  std::vector<int> all(images.size());
  std::iota(all.begin(), all.end(), 0);
  RefineSome(images, all, std::vector<int64_t>(all.begin(), all.end()), camera, options, maps);
  kept_ = SetOf(images, by_pixels);
  kept_.KeepMaps(*maps);
}

ImageCache FrameRefiner::Images() const {
  ImageCache images = frames_.Images();
  images.names = kept_.names();
  return images;
}

void FrameRefiner::AddFrames(const ImageCache& images,
                             const std::vector<CoordinateMap>& fine_targets,
                             const std::vector<Pose>& poses,
                             const Intrinsics& camera,
                             const FrameRefineOptions& options,
                             std::vector<CoordinateMap>* maps) {
  PC_ASSERT(!empty() && kept_.has_maps(), "frames added to a refiner without frames");
  PC_ASSERT(maps->size() == images.size(), "{} maps for {} images", maps->size(), images.size());
  if (images.size() == 0) return;
  // The old frames' kept maps, as maps of the new frames' grid.
  const int64_t old_frames = kept_.size();
  std::vector<CoordinateMap> kept(static_cast<size_t>(old_frames), maps->front());
  for (size_t f = 0; f < kept.size(); ++f) kept_.CopyMap(static_cast<int64_t>(f), &kept[f]);
  ImageCache frames = Images();
  std::vector<CoordinateMap> fine = frames_.FineTargets();
  std::vector<Pose> frame_poses = frames_.poses();
  frames.Append(images);
  fine.insert(fine.end(), fine_targets.begin(), fine_targets.end());
  frame_poses.insert(frame_poses.end(), poses.begin(), poses.end());
  frames_ = FrameMatcher::Build(frames, fine, frame_poses);
  // The new frames refined against every other frame.
  std::vector<int> all(images.size());
  std::iota(all.begin(), all.end(), 0);
  std::vector<int64_t> itself(images.size());
  std::iota(itself.begin(), itself.end(), old_frames);
  RefineSome(images, all, itself, camera, options, maps);
  kept.insert(kept.end(), maps->begin(), maps->end());
  kept_ = SetOf(frames, kept_.by_pixels());
  kept_.KeepMaps(kept);
}

void FrameRefiner::Refine(const ImageCache& images,
                          const Intrinsics& camera,
                          const FrameRefineOptions& options,
                          std::vector<CoordinateMap>* maps) const {
  // Training frames get their kept maps; the rest are refined.
  std::vector<int> others;
  for (size_t k = 0; k < images.size(); ++k) {
    const int64_t frame = kept_.has_maps() ? kept_.Find(images, k) : -1;
    if (frame < 0) {
      others.push_back(static_cast<int>(k));
      continue;
    }
    kept_.CopyMap(frame, &(*maps)[k]);
  }
  RefineSome(images, others, {}, camera, options, maps);
}

void FrameRefiner::RefineSome(const ImageCache& images,
                              const std::vector<int>& refined,
                              const std::vector<int64_t>& itself,
                              const Intrinsics& camera,
                              const FrameRefineOptions& options,
                              std::vector<CoordinateMap>* maps) const {
  if (refined.empty()) return;
  std::vector<CoordinateMap> some;
  for (const int k : refined) some.push_back((*maps)[static_cast<size_t>(k)]);
  frames_.RefineMaps(refined.size() == images.size() ? images : images.Subset(refined),
                     camera,
                     options,
                     itself,
                     &some);
  for (size_t j = 0; j < refined.size(); ++j) {
    (*maps)[static_cast<size_t>(refined[j])] = std::move(some[j]);
  }
}

void FrameRefiner::Save(torch::serialize::OutputArchive& archive) const {
  torch::serialize::OutputArchive frames;
  frames_.Save(frames);
  frames.write("training_maps", kept_.maps());
  // A file of before the names, adapted, stays one (its frames unnamed).
  if (!kept_.by_pixels()) kept_.WriteNames(frames);
  archive.write("frame_refine", frames);
}

void FrameRefiner::Load(torch::serialize::InputArchive& archive,
                        const std::string& where,
                        int width,
                        int height,
                        int64_t cells) {
  torch::serialize::InputArchive frames;
  torch::Tensor kept;
  try {
    archive.read("frame_refine", frames);
    frames.read("training_maps", kept);
  } catch (const c10::Error&) {
    ThrowInputError("{}: a model with the frame refinement without its frames", where);
  }
  frames_ = FrameMatcher::Load(frames, where, /*need_poses=*/true);
  PC_CHECK_INPUT(frames_.width() == width && frames_.height() == height &&
                     kept.scalar_type() == torch::kFloat32 &&
                     kept.sizes() == torch::IntArrayRef({frames_.frames(), cells, 3}),
                 "{}: the frame refinement's frames do not fit the network's input",
                 where);
  std::vector<std::string> names;
  if (FrameSet::ReadNames(frames, where, frames_.frames(), &names)) {
    kept_ = FrameSet::Named(std::move(names));
  } else {
    kept_ = SetOf(frames_.Images(), /*by_pixels=*/true);
  }
  kept_.KeepMaps(kept);
}

}  // namespace posecompass::internal
