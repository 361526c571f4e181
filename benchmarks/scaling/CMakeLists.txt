# scaling: cost per particle-step against mass flow (x1, x10, x100) and for a dense bed of up to
# 1e5 shots (issue 7). A plain program with a table. `bench` runs a short version.
add_executable(scaling main.cpp)
target_link_libraries(scaling PRIVATE peendem::peendem peendem_project_options)
peendem_add_bench(scaling --time-ms 0.5 --factors 1,10 --bed 1000,10000 --bed-steps 100)
