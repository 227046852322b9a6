// The option registrations of the velocimetry library (core/options.h): one line per field, the single
// source of the CLI flags, the project file's `ptv:` keys, options.json and the Python keywords.
// CLI flags that users' scripts know (--fps, --template-px, ...) are kept by Flag().
#include "core/options.h"
#include "velocimetry/coregistration.h"
#include "velocimetry/frame_source.h"
#include "velocimetry/lspiv.h"
#include "velocimetry/lspiv_stage.h"
#include "velocimetry/ortho.h"
#include "velocimetry/ptv.h"
#include "velocimetry/ptv_stage.h"
#include "velocimetry/resection.h"
#include "velocimetry/search_mask.h"
#include "velocimetry/stiv.h"
#include "velocimetry/stiv_stage.h"
#include "velocimetry/tracking.h"

namespace rivermetry {

void DescribeOptions(OptionGroup g, FrameSourceOptions& o) {
  g.Add("frame_rate_override_hz", &o.frame_rate_override_hz,
        "frame-rate override in Hz: timestamps (index - first) / rate (0: the container's timestamps)")
      .Flag("fps");
  g.Add("folder_frame_rate_hz", &o.folder_frame_rate_hz, "frame rate of a folder of frames, Hz").Flag("folder-fps");
  g.Add("first_frame", &o.first_frame, "index of the first frame used");
  g.Add("max_frames", &o.max_frames, "frames used at most (-1: to the end)");
  g.Add("max_read_retries", &o.max_read_retries, "consecutive failed reads before the stream counts as ended");
  g.Add("queue_frames", &o.queue_frames, "decoded frames buffered by the decoding thread");
  g.Add("skip_duplicates", &o.skip_duplicates, "drop a frame identical to its predecessor");
  g.Add("duplicate_max_mean_abs_diff", &o.duplicate_max_mean_abs_diff,
        "grey levels: a mean |difference| at or below this is a duplicate frame");
}

void DescribeOptions(OptionGroup g, DetectionOptions& o) {
  g.Add("detect_every_n_frames", &o.detect_every_n_frames, "new features every N frames (paper: 15)")
      .Flag("detect-every");
  g.Add("max_features", &o.max_features, "features per detection");
  g.Add("quality_level", &o.quality_level, "Shi-Tomasi relative corner quality");
  g.Add("min_distance_px", &o.min_distance_px, "distance between detected features, px");
  g.Add("block_size_px", &o.block_size_px, "Shi-Tomasi neighbourhood, px");
  g.Add("grid_cells", &o.grid_cells, "detection per cell of a grid x grid division of the mask (1: whole box)");
  g.Add("grid_global_quality", &o.grid_global_quality,
        "a cell's corners must also reach this fraction of the best corner of the whole box");
  g.Add("min_brightness", &o.min_brightness, "drop features darker than this grey value (0: off)");
  g.Add("cluster_radius_px", &o.cluster_radius_px, "glare test radius, px");
  g.Add("cluster_max_neighbours", &o.cluster_max_neighbours,
        "more neighbours than this within the radius: glare, dropped (-1: off)");
}

void DescribeOptions(OptionGroup g, TrackerOptions& o) {
  g.AddChoice("method", &o.method, {"ncc", "lk"}, "tracker: NCC template matching (paper) or pyramidal Lucas-Kanade")
      .Flag("tracker");
  g.Add("track_length_frames", &o.track_length_frames, "frames a feature is followed for (paper: 20)")
      .Flag("track-length");
  g.Add("template_size_px", &o.template_size_px, "NCC template side, px (odd)").Flag("template-px");
  g.Add("search_margin_px", &o.search_margin_px, "search +- margin around the predicted position, px");
  g.Add("predicted_margin_px", &o.predicted_margin_px,
        "search margin once a track has a displacement to predict from, px");
  g.Add("search_offset_x_px", &o.search_offset_px.x(), "constant offset of the search centre, x, px")
      .Flag("search-offset-x");
  g.Add("search_offset_y_px", &o.search_offset_px.y(), "constant offset of the search centre, y, px")
      .Flag("search-offset-y");
  g.Add("predict", &o.predict, "centre the search on the last displacement (constant velocity)");
  g.AddChoice("template_update", &o.template_update, {"first", "previous"},
              "first: match every frame against the detection template; previous: new template each step (paper)");
  g.AddChoice("subpixel", &o.subpixel, {"parabola", "gaussian", "centroid"}, "sub-pixel peak estimator");
  g.Add("min_score", &o.min_score, "NCC peak below this ends the track");
  g.Add("min_template_std", &o.min_template_std, "grey-value std below this: template too uniform, track ends");
  g.Add("forward_backward", &o.forward_backward, "forward-backward consistency check");
  g.Add("forward_backward_max_px", &o.forward_backward_max_px, "forward-backward disagreement allowed, px");
  g.Add("lk_window_px", &o.lk_window_px, "Lucas-Kanade window, px");
  g.Add("lk_levels", &o.lk_levels, "Lucas-Kanade pyramid levels");
}

void DescribeOptions(OptionGroup g, TrackFilterOptions& o) {
  g.Add("min_tracked_fraction", &o.min_tracked_fraction, "filter: points / frames the track could have had")
      .Flag("min-fraction");
  g.Add("min_step_px", &o.min_step_px, "filter: each step at least, px");
  g.Add("max_step_px", &o.max_step_px, "filter: each step at most, px");
  g.Add("max_direction_std_deg", &o.max_direction_std_deg, "filter: circular std of the step directions, degrees");
  g.Add("max_direction_range_deg", &o.max_direction_range_deg, "filter: range of the step directions, degrees");
  g.Add("max_main_direction_deviation_deg", &o.max_main_direction_deviation_deg,
        "filter: deviation from the main flow direction (world), degrees")
      .Flag("max-main-deviation-deg");
  g.Add("statistical_k", &o.statistical_k, "filter: speed within mean +- k sigma (0: off)").Flag("stat-k");
  g.Add("local_filter", &o.local_filter, "filter: compare each track with its neighbours");
  g.Add("local_radius_m", &o.local_radius_m, "local filter: neighbourhood radius, m");
  g.Add("local_max_relative_deviation", &o.local_max_relative_deviation,
        "local filter: |speed - neighbours' median| / median above this is rejected");
  g.Add("local_min_neighbours", &o.local_min_neighbours, "local filter: neighbours needed for the test");
}

void DescribeOptions(OptionGroup g, CoregistrationOptions& o) {
  g.AddChoice("detector", &o.detector, {"lk", "orb", "sift", "akaze", "harris"},
              "co-registration: Lucas-Kanade from the reference, or descriptor matching");
  g.Add("max_keypoints", &o.max_keypoints, "co-registration: keypoints per frame (lk: corners in the reference)");
  g.Add("lk_max_fb_error_px", &o.lk_max_fb_error_px, "lk: forward-backward disagreement dropping a point, px");
  g.Add("ratio_test", &o.ratio_test, "Lowe's ratio of best to second-best descriptor distance");
  g.Add("back_and_forth", &o.back_and_forth, "keep only matches that are also best in the reverse direction");
  g.Add("frame_to_frame", &o.frame_to_frame, "descriptors: chain frame-to-frame homographies");
  g.Add("min_good_matches", &o.min_good_matches, "matches needed after the ratio test").Flag("coreg-min-matches");
  g.Add("min_inliers", &o.min_inliers, "RANSAC inliers needed");
  g.Add("min_inlier_ratio", &o.min_inlier_ratio, "inliers / good matches needed");
  g.Add("ransac_threshold_px", &o.ransac_threshold_px, "RANSAC reprojection threshold, px");
  g.Add("max_condition", &o.max_condition, "condition number of the homography allowed (normalised coordinates)");
  g.Add("max_area_change", &o.max_area_change, "fraction by which the mapped frame outline's area may change");
  g.Add("mask_dilate_px", &o.mask_dilate_px, "water mask dilation before excluding it, px");
  g.Add("num_check_templates", &o.num_check_templates, "stable templates for the accuracy measure (0: off)");
  g.Add("check_template_px", &o.check_template_px, "size of the check templates, px");
  g.Add("check_search_px", &o.check_search_px, "search margin of the check templates, px");
  g.Add("check_every_n_frames", &o.check_every_n_frames, "measure the stable-template accuracy every N frames");
}

void DescribeOptions(OptionGroup g, PtvOptions& o) {
  DescribeOptions(g.Sub("frames"), o.frames);
  DescribeOptions(g.Sub("detection"), o.detection);
  DescribeOptions(g.Sub("tracker"), o.tracker);
  DescribeOptions(g.Sub("filters"), o.filters);
  g.AddChoice("background", &o.background, {"auto", "on", "off"},
              "static background removal (auto: on for a fixed camera)");
  g.Add("background_frames", &o.background_frames, "frames in the background median");
  g.Add("background_step", &o.background_step, "frame step between background frames");
  g.Add("background_gain", &o.background_gain, "enhanced = 128 + gain * (frame - background)");
  g.Add("coregister", &o.coregister, "co-register every frame to the first one (moving camera)");
  DescribeOptions(g.Sub("coregistration", "coreg-"), o.coregistration);
  g.Add("min_registered_fraction", &o.min_registered_fraction, "fewer registered frames is a processing error");
  g.Add("max_incidence_deg", &o.max_incidence_deg, "rays flatter than this to the water plane's normal are dropped");
  g.AddChoice("velocity_method", &o.velocity_method, {"fit", "endpoints"},
              "track velocity: least squares over all points, or the end points (paper)");
}

void DescribeOptions(OptionGroup g, SearchMaskOptions& o) {
  g.Add("buffer_m", &o.buffer_m, "model parts below the water level minus this are water, m");
  g.Add("point_radius_px", &o.point_radius_px, "point clouds: disc radius painted per projected point, px");
  g.Add("closing_px", &o.closing_px, "morphological closing of the mask, px (0: none)");
  g.Add("largest_contour_only", &o.largest_contour_only, "keep the largest water region only");
  g.Add("erode_px", &o.erode_px, "shrink the final mask, px");
}

void DescribeOptions(OptionGroup g, ResectionOptions& o) {
  g.Add("min_gcps", &o.min_gcps, "resection: GCPs needed").Flag("min-pose-gcps");
  g.Add("min_spread_ratio", &o.min_spread_ratio, "resection: 2nd / 1st principal extent of the GCPs (collinearity)");
  g.Add("min_image_spread_px", &o.min_image_spread_px, "resection: 2nd principal extent of the GCP pixels, px");
  g.Add("outlier_threshold_px", &o.outlier_threshold_px, "resection: a GCP with a larger residual may be rejected, px")
      .Flag("gcp-outlier-px");
  g.Add("outlier_median_factor", &o.outlier_median_factor,
        "resection: ... and only when its residual exceeds this factor times the median");
  g.Add("max_rms_px", &o.max_rms_px, "resection: final RMS above this is a processing error, px")
      .Flag("max-pose-rms-px");
  g.Add("huber_px", &o.huber_px, "resection: Huber loss scale, px");
  g.Add("pixel_sigma_px", &o.pixel_sigma_px, "resection: a-priori image measurement sigma, px");
  g.Add("reject_outliers", &o.reject_outliers, "resection: robust rejection of bad GCPs")
      .FlagSetsFalse("keep-all-gcps");
  DescribeOptions(g.Sub("planar", "planar-"), o.planar);
}

void DescribeOptions(OptionGroup g, PlanarPoseOptions& o) {
  g.Add("max_off_plane_m", &o.max_off_plane_m, "planar pose: GCP distance from the GCPs' best-fit plane allowed, m");
  g.Add("max_focal_rel_std", &o.max_focal_rel_std,
        "planar pose: focal std / focal above this means the GCPs do not determine the focal");
  g.Add("max_homography_condition", &o.max_homography_condition,
        "planar pose: condition number of the normalised DLT homography allowed");
  g.AddChoice("distortion", &o.distortion, {"auto", "k1", "fixed"},
              "planar pose: the lens' k1: auto (estimated when no camera file gives the lens and there are "
              "min_gcps_for_k1 GCPs), k1 (estimated, from 4 GCPs), fixed (the camera file's, none without one)");
  g.Add("min_gcps_for_k1", &o.min_gcps_for_k1, "planar pose: GCPs needed to estimate k1 with distortion = auto");
}

void DescribeOptions(OptionGroup g, PtvStageOptions& o) {
  DescribeOptions(g, o.ptv);
  DescribeOptions(g.Sub("mask", "mask-"), o.mask);
  DescribeOptions(g.Sub("resection", "resection-"), o.resection);
}

void DescribeOptions(OptionGroup g, OrthoOptions& o) {
  g.Add("cell_size_m", &o.cell_size_m, "ortho grid spacing on the water, m (0: the water pixels' median footprint)");
  g.Add("max_incidence_deg", &o.max_incidence_deg, "water pixels whose ray is flatter to the normal are left out, deg");
  g.Add("max_cells", &o.max_cells, "a larger ortho grid is an input error (memory guard)");
  g.Add("bounds", &o.bounds, "ortho extent x_min, y_min, x_max, y_max in world (default: the mask's footprint)");
}

void DescribeOptions(OptionGroup g, LspivOptions& o) {
  DescribeOptions(g.Sub("frames"), o.frames);
  DescribeOptions(g.Sub("ortho", "ortho-"), o.ortho);
  g.Add("window_px", &o.window_px, "interrogation area, ortho cells").Flag("window");
  g.Add("overlap", &o.overlap, "overlap of neighbouring windows (0 .. 0.9; vectors every window_px * (1 - overlap) cells)");
  g.Add("search_margin_px", &o.search_margin_px, "pass 1: search area beyond the window on each side, cells");
  g.Add("refine_margin_px", &o.refine_margin_px, "pass 2: margin around the predicted displacement, cells");
  g.Add("frame_step", &o.frame_step, "frames between the two images of a pair (0: automatic)");
  g.Add("target_displacement_px", &o.target_displacement_px, "automatic frame step: texture displacement aimed at, cells");
  g.Add("max_frame_step", &o.max_frame_step, "automatic frame step: at most this");
  g.Add("per_window_step", &o.per_window_step,
        "ensemble, frame_step 0: slow windows get a longer frame step (up to max_frame_step) reaching "
        "target_displacement_px");
  g.Add("predictor_pairs", &o.predictor_pairs, "pass 1 (predictor): frame pairs spread over the clip");
  g.Add("pair_stride", &o.pair_stride,
        "pass 2: every n-th pair at the frame step (1: every pair; 0: the frame step, each frame in two pairs)");
  g.AddChoice("mode", &o.mode, {"ensemble", "pairs"},
              "ensemble correlation over all pairs, or the median of per-pair vectors");
  g.Add("min_valid_fraction", &o.min_valid_fraction, "water fraction of a window needed");
  g.AddChoice("background", &o.background, {"auto", "on", "off"},
              "temporal median background removal (auto: on for every camera, co-registered frames too)");
  g.Add("background_frames", &o.background_frames, "frames in the background median (spread over the clip)");
  g.Add("intensity_threshold", &o.intensity_threshold,
        "grey levels: cells below this after the background is removed are zeroed (particle videos: 6; 0: off)");
  g.Add("min_peak_ratio", &o.min_peak_ratio, "validation: primary / secondary correlation peak at least");
  g.Add("min_correlation", &o.min_correlation, "validation: normalised correlation at the peak at least");
  g.Add("median_test_threshold", &o.median_test_threshold, "validation: normalised median test threshold");
  g.Add("median_test_epsilon_px", &o.median_test_epsilon_px, "validation: normalised median test noise level, cells");
  g.Add("min_speed_m_s", &o.min_speed_m_s, "validation: slower vectors are rejected, m/s");
  g.Add("max_speed_m_s", &o.max_speed_m_s, "validation: faster vectors are rejected, m/s");
  g.Add("main_direction_deg", &o.main_direction_deg,
        "flow direction, deg clockwise from north (< 0: the vectors' median direction)");
  g.Add("max_direction_deviation_deg", &o.max_direction_deviation_deg,
        "validation: deviation from the main flow direction at most, deg");
  g.Add("coregister", &o.coregister, "co-register every frame to the first one (moving camera)");
  DescribeOptions(g.Sub("coregistration", "coreg-"), o.coregistration);
  g.Add("min_registered_fraction", &o.min_registered_fraction, "fewer registered frames is a processing error");
  g.Add("max_memory_mb", &o.max_memory_mb, "ortho frames kept in memory at most, MB");
}

void DescribeOptions(OptionGroup g, LspivStageOptions& o) {
  DescribeOptions(g, o.lspiv);
  DescribeOptions(g.Sub("mask", "mask-"), o.mask);
  DescribeOptions(g.Sub("resection", "resection-"), o.resection);
}

Json PtvOptions::ToJson() const {
  PtvOptions copy = *this;
  OptionTable t;
  DescribeOptions(t.Root(), copy);
  return t.ToJson();
}

}  // namespace rivermetry

// ---- STIV (velocimetry/stiv.h, velocimetry/stiv_stage.h)
namespace rivermetry {

void DescribeOptions(OptionGroup g, StivOptions& o) {
  g.Add("lines_csv", &o.lines_csv, "search lines CSV x0,y0,x1,y1[,id] in world metres (instead of stations)");
  g.Add("section_profile_csv", &o.section_profile_csv,
        "section profile CSV (sections stage): its first and last point give the section line");
  g.Add("section_id", &o.section_id, "section of section_profile_csv (empty: its only section)");
  g.Add("section_line", &o.section_line, "section line x0,y0,x1,y1 in world metres");
  g.Add("stations", &o.stations, "stations spread evenly on the section line");
  g.Add("station_spacing_m", &o.station_spacing_m, "one station every this many metres instead, m (0: off)");
  g.Add("flow_azimuth_deg", &o.flow_azimuth_deg,
        "direction of the lines at stations, degrees clockwise from north (< 0: the section's normal)");
  g.Add("line_length_m", &o.line_length_m, "length of a search line at a station, m");
  g.Add("band_lines", &o.band_lines,
        "parallel search lines per station (odd), spread across it; the station's speed is their mean (1: one line)");
  g.Add("band_width_m", &o.band_width_m,
        "distance between a station's outermost band lines, m (0: 0.15 x line_length_m)");
  g.Add("sample_spacing_m", &o.sample_spacing_m,
        "spacing of the samples along a line, m (0: the image's finest ground sampling along it)");
  g.Add("max_samples", &o.max_samples, "samples per line at most");
  g.Add("min_inside_fraction", &o.min_inside_fraction,
        "fraction of a line's samples that must lie in the image and the water mask");
  g.Add("max_incidence_deg", &o.max_incidence_deg, "rays flatter than this to the water's normal count as outside");
  g.Add("max_sti_frames", &o.max_sti_frames, "frames per space-time image at most (the rest is not read)");
  g.Add("min_frames", &o.min_frames, "usable frames needed");
  g.Add("remove_temporal_mean", &o.remove_temporal_mean, "subtract each STI column's mean over time");
  g.Add("remove_row_mean", &o.remove_row_mean, "subtract each STI row's mean (exposure changes)");
  g.AddChoice("method", &o.method, {"xcorr", "tensor", "fft"},
              "streak slope: lag cross-correlation of the STI rows, structure tensor, or the 2-D FFT spectrum's "
              "principal direction")
      .Flag("stiv-method");
  g.Add("smoothing_px", &o.smoothing_px, "Gaussian sigma on the STI before gradients, STI pixels");
  g.Add("min_coherence", &o.min_coherence, "fft, tensor: structure-tensor coherence below this: low_coherence");
  g.Add("min_correlation", &o.min_correlation,
        "xcorr: correlation peak of rows one time step apart below this: low_correlation");
  g.Add("min_texture_std", &o.min_texture_std, "grey-level std of the filtered STI below this: no_texture");
  g.Add("max_saturated_fraction", &o.max_saturated_fraction,
        "fraction of samples at <= 2 or >= 253 grey above this: saturated");
  g.Add("min_speed_m_s", &o.min_speed_m_s, "speed below this: speed_limits, m/s");
  g.Add("max_speed_m_s", &o.max_speed_m_s, "speed above this: speed_limits, m/s");
  g.Add("min_registered_fraction", &o.min_registered_fraction,
        "moving camera: fraction of frames with a homography or pose needed");
}

void DescribeOptions(OptionGroup g, StivStageOptions& o) {
  DescribeOptions(g, o.stiv);
  DescribeOptions(g.Sub("frames"), o.frames);
  DescribeOptions(g.Sub("mask", "mask-"), o.mask);
  DescribeOptions(g.Sub("resection", "resection-"), o.resection);
  g.Add("coregister", &o.coregister, "co-register every frame to the first one (moving camera)");
  DescribeOptions(g.Sub("coregistration", "coreg-"), o.coregistration);
}

}  // namespace rivermetry
