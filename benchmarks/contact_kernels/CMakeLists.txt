# bench_contact_kernels: scalar vs SIMD pair-force loops, machine limits, roofline fractions.
# Compiled for PEENDEM_MARCH (native by default) through peendem_project_options.
add_executable(bench_contact_kernels main.cpp)
target_link_libraries(bench_contact_kernels PRIVATE benchmark::benchmark peendem::peendem
                                                    peendem_project_options)
peendem_add_bench(bench_contact_kernels --benchmark_min_time=0.05)
