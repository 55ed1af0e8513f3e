# rovdepth-evaluate: depth and tool-distance RMSE by range on the synthetic dive against its exact
# geometry (the paper's section 6.1), as a table, evaluation.csv and rmse_vs_range.png.
add_executable(rovdepth-evaluate ${CMAKE_CURRENT_LIST_DIR}/evaluate_main.cpp)
target_link_libraries(rovdepth-evaluate PRIVATE rovdepth_app rovdepth_command_line)
set_target_properties(rovdepth-evaluate PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
