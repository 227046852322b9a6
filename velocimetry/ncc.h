// Normalised cross-correlation template matching with sub-pixel peak refinement (shared by the tracker
// and the co-registration accuracy check).
//
// Positions are template CENTRES in pixels (rivermetry convention: centre of the top-left pixel = (0, 0)).
// A template of odd size t centred at c covers pixels c - (t-1)/2 ... c + (t-1)/2 (sampled bilinearly
// at sub-pixel centres, cv::getRectSubPix).
#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace rivermetry {

enum class SubpixelMethod {
  kParabola,   // 2D quadratic (with cross term) through the 3x3 NCC scores around the peak
  kGaussian,   // the same on the log of the scores (a Gaussian peak); parabola where scores are <= 0
  kCentroid,   // weighted centroid of the 3x3 scores above their minimum (the paper's weighted-centroid peak)
};
// The paper refines by phase correlation of template and matched patch; on 11 px patches OpenCV's
// phaseCorrelate was measured here to be off by 0.1-0.5 px at half-pixel shifts, so it is not offered.
SubpixelMethod ParseSubpixelMethod(const std::string& name);  // parabola, gaussian, centroid
const char* ToString(SubpixelMethod m);

struct NccMatch {
  bool ok = false;
  cv::Point2d center;       // matched template centre in the image (sub-pixel)
  double score = 0;         // NCC peak value
  bool at_border = false;   // the peak lay on the search window's border (displacement exceeds the search)
};

// Extracts a t x t template (CV_8U) centred at `center` (sub-pixel). Returns false if it leaves the image.
bool ExtractTemplate(const cv::Mat& gray, cv::Point2d center, int size_px, cv::Mat* templ);

// Searches `templ` (CV_8U, odd square size) in `gray` around `predicted_center` within +-margin_px and
// refines the peak. ok is false when the window leaves the image or the peak lies on the window border.
NccMatch MatchTemplateNcc(const cv::Mat& gray, const cv::Mat& templ, cv::Point2d predicted_center, int margin_px,
                          SubpixelMethod method);

// Standard deviation of a template's grey values (low-variance templates make NCC meaningless:
// a constant template scores 1.0 everywhere).
double TemplateStdDev(const cv::Mat& templ);

}  // namespace rivermetry
