#pragma once
/// @file json_matrix.hpp
/// A matrix in the command line's JSON: an array of rows.
#include <Eigen/Dense>
#include <nlohmann/json.hpp>

namespace helisim::cli {

inline nlohmann::json matrix_json(const Eigen::MatrixXd& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < m.rows(); ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (int j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    rows.push_back(row);
  }
  return rows;
}

}  // namespace helisim::cli
