#include "posecompass/regressor/map_relative/frame_refiner.h"

#include <utility>

#include "posecompass/util/error.h"

namespace posecompass::internal {

void FrameRefiner::Fit(const ImageCache& images,
                       const std::vector<CoordinateMap>& fine_targets,
                       const std::vector<Pose>& poses,
                       const Intrinsics& camera,
                       const FrameRefineOptions& options,
                       std::vector<CoordinateMap>* maps) {
  frames_ = FrameMatcher::Build(images, fine_targets, poses);
  kept_ = FrameSet();  // every frame refined against the others
  Refine(images, camera, options, maps);
  kept_ = frames_.frame_set();
  kept_.KeepMaps(*maps);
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
  std::vector<CoordinateMap> kept(static_cast<size_t>(kept_.size()), maps->front());
  for (size_t f = 0; f < kept.size(); ++f) kept_.CopyMap(static_cast<int64_t>(f), &kept[f]);
  ImageCache frames = frames_.Images();
  std::vector<CoordinateMap> fine = frames_.FineTargets();
  std::vector<Pose> frame_poses = frames_.poses();
  frames.Append(images);
  fine.insert(fine.end(), fine_targets.begin(), fine_targets.end());
  frame_poses.insert(frame_poses.end(), poses.begin(), poses.end());
  frames_ = FrameMatcher::Build(frames, fine, frame_poses);
  kept_ = FrameSet();  // the new frames refined against every other frame
  Refine(images, camera, options, maps);
  kept.insert(kept.end(), maps->begin(), maps->end());
  kept_ = frames_.frame_set();
  kept_.KeepMaps(kept);
}

void FrameRefiner::Refine(const ImageCache& images,
                          const Intrinsics& camera,
                          const FrameRefineOptions& options,
                          std::vector<CoordinateMap>* maps) const {
  // Training frames get their kept maps; the rest are refined.
  std::vector<int> others;
  for (size_t k = 0; k < images.size(); ++k) {
    const int64_t frame = kept_.has_maps() ? kept_.Find(images.image(k)) : -1;
    if (frame < 0) {
      others.push_back(static_cast<int>(k));
      continue;
    }
    kept_.CopyMap(frame, &(*maps)[k]);
  }
  if (others.empty()) return;
  std::vector<CoordinateMap> refined;
  for (const int k : others) refined.push_back((*maps)[static_cast<size_t>(k)]);
  frames_.RefineMaps(
      others.size() == images.size() ? images : images.Subset(others), camera, options, &refined);
  for (size_t j = 0; j < others.size(); ++j) {
    (*maps)[static_cast<size_t>(others[j])] = std::move(refined[j]);
  }
}

void FrameRefiner::Save(torch::serialize::OutputArchive& archive) const {
  torch::serialize::OutputArchive frames;
  frames_.Save(frames);
  frames.write("training_maps", kept_.maps());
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
  kept_ = frames_.frame_set();
  kept_.KeepMaps(kept);
}

}  // namespace posecompass::internal
