// CSV tables, ground control points and image observations.
//
// CSV: comma-separated (also ';' or tab, detected from the header), first non-comment line is the
// header, '#' starts a comment line, fields may be double-quoted. Errors name file:line and the column.
//
// GCP file:                 id,X,Y,Z[,sigma_xy,sigma_z][,check]    (X = easting, Y = northing, Z = height, m)
//   `check` (0/1, true/false) marks check points, left out of adjustments and reported separately.
// Image observation file:   image,id,x,y                           (pixels, rivermetry convention)
#pragma once

#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace rivermetry {

class CsvTable {
 public:
  static CsvTable Read(const std::string& path);
  static CsvTable Parse(const std::string& text, const std::string& name);

  const std::vector<std::string>& header() const { return header_; }
  size_t rows() const { return rows_.size(); }
  bool HasColumn(const std::string& name) const { return Find(name) >= 0; }
  // Column index by (case-insensitive) name; throws InputError "<file>: missing column 'X' (have: ...)".
  int Column(const std::string& name) const;
  int Find(const std::string& name) const;  // -1 if absent
  const std::string& Cell(size_t row, int col) const { return rows_[row][col]; }
  double Number(size_t row, int col) const;  // throws "<file>:<line>: column 'X' value 'abc' is not a number"
  int64_t Integer(size_t row, int col) const;
  bool Boolean(size_t row, int col) const;
  int LineOf(size_t row) const { return lines_[row]; }
  const std::string& name() const { return name_; }

 private:
  std::string name_;
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
  std::vector<int> lines_;
};

struct Gcp {
  std::string id;
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();
  double sigma_xy_m = 0.01;
  double sigma_z_m = 0.02;
  bool is_check = false;
};
std::vector<Gcp> ReadGcps(const std::string& path);
void WriteGcps(const std::string& path, const std::vector<Gcp>& gcps);

struct ImageObservation {
  std::string image;   // image file name (no directory)
  std::string id;      // GCP / point id
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
};
std::vector<ImageObservation> ReadImageObservations(const std::string& path);
void WriteImageObservations(const std::string& path, const std::vector<ImageObservation>& obs);

// Writes a CSV with a header and rows (numbers formatted by the caller), atomically.
void WriteCsv(const std::string& path, const std::vector<std::string>& header,
              const std::vector<std::vector<std::string>>& rows);

}  // namespace rivermetry
