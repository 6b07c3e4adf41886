atu_layer(fit
  SOURCES binding.cpp foot_contacts.cpp registration.cpp shading_term.cpp temporal_filter.cpp landmark_calibration.cpp tracker.cpp tracking_losses.cpp tracking_observations.cpp trajectory.cpp world_landmark_targets.cpp world_angle_targets.cpp landmark_fit.cpp
  DEPS atu_body atu_render atu_vision
  TORCH)

atu_layer_tests(fit SOURCES binding_test.cpp trajectory_test.cpp foot_contacts_test.cpp shading_term_test.cpp temporal_filter_test.cpp landmark_calibration_test.cpp tracker_test.cpp tracking_losses_test.cpp tracking_observations_test.cpp world_landmark_targets_test.cpp world_angle_targets_test.cpp landmark_fit_test.cpp TORCH)
atu_benchmark(shading_term_benchmark SOURCES shading_term_benchmark.cpp DEPS atu_fit atu_body)
