pc_add_module(ranking
  SOURCES pose_index.cc ranking.cc score_table.cc candidate_scores.cc selection.cc
          diverse_selection.cc
  DEPS posecompass_io posecompass_geometry posecompass_util TBB::tbb nanoflann::nanoflann)
pc_add_test(ranking_test
  SOURCES pose_index_test.cc ranking_test.cc score_table_test.cc candidate_scores_test.cc
          selection_test.cc diverse_selection_test.cc
  DEPS posecompass_ranking posecompass_io posecompass_synth posecompass_util)
