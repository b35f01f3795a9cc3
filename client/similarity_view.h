// How a similarity matrix (JobResult.similarity_matrix) looks to people: an
// aligned table for the terminal and an SVG heatmap for a file.
#ifndef POLICY_REUSE_CLIENT_SIMILARITY_VIEW_H_
#define POLICY_REUSE_CLIENT_SIMILARITY_VIEW_H_

#include <string>

#include "policyreuse/v1/policy_reuse.pb.h"

namespace prclient {

// One row per policy reused (Pi_i) and one column per task (Omega_j, named
// by the policy it belongs to), "W ± sd" in each cell, every column's
// largest entry marked with '*'; a header line says how it was measured.
// Ids rather than full names: the matrix is of one resource kind.
std::string FormatSimilarityTable(const policyreuse::v1::SimilarityMatrix& matrix);

// The matrix as a standalone SVG heatmap (the shared pr_svg drawing), its
// title naming the job.
std::string RenderSimilaritySvg(const policyreuse::v1::SimilarityMatrix& matrix,
                                const std::string& job);

}  // namespace prclient

#endif  // POLICY_REUSE_CLIENT_SIMILARITY_VIEW_H_
