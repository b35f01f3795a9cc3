# The paper's experiments: pr_paper holds the figure definitions and their
# CSV/SVG/table writers (reused by tests and benchmarks); prexperiment is the
# command line that runs them.
# pr_svg: what the SVG documents share, with no dependency but Abseil, so
# that prclient (which takes nothing of the core) draws heatmaps with it.
add_library(pr_svg svg_heatmap.cc svg_xml.cc)
target_include_directories(pr_svg PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pr_svg PUBLIC absl::strings absl::str_format)

add_library(pr_paper
  csv.cc
  file_util.cc
  gain_table.cc
  method_figures.cc
  paper_figures.cc
  svg_plot.cc
)
target_link_libraries(pr_paper PUBLIC pr_core pr_svg absl::strings absl::str_format)

add_executable(prexperiment prexperiment_main.cc)
target_link_libraries(prexperiment PRIVATE pr_paper absl::flags absl::flags_parse absl::flags_usage)
