# soak: 1e5 shots through the paper's scene (a few minutes): energy balance, memory high-water
# mark and throughput at the start and the end, and the stability guard's cost. Not in the
# `bench` target's default run (it takes more than a minute); run it by hand:
#   build/release/benchmarks/soak/soak [shots] [ab_repeats] [ab_shots]
add_executable(soak main.cpp)
target_link_libraries(soak PRIVATE peendem::peendem peendem_project_options)
