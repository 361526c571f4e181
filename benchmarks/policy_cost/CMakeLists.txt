# policy_cost: CPU ns per particle-step and sizeof(Simulation) with each policy left out (issue 5).
# A plain program with a table (not Google Benchmark): one scene run is seconds long and the
# variants are interleaved across repeats. `bench` runs a short version (1000 shots, 3 repeats).
add_executable(policy_cost main.cpp)
target_link_libraries(policy_cost PRIVATE peendem::peendem peendem_project_options)
peendem_add_bench(policy_cost 1000 3)
