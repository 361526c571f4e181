# bench_contact_kernels: scalar vs SIMD pair-force loops, machine limits, roofline fractions.
# Compiled for PEENDEM_MARCH (native by default) through peendem_project_options. With
# PEENDEM_KERNEL_DISPATCH the SIMD kernels are also built for sse4.2, avx2 and avx512 and picked
# at run time (BM_*_simd_dispatched).
add_executable(bench_contact_kernels main.cpp)
target_link_libraries(bench_contact_kernels PRIVATE benchmark::benchmark peendem::peendem
                                                    peendem_project_options)
if(PEENDEM_KERNEL_DISPATCH)
  peendem_add_dispatched_kernels(bench_contact_kernels_dispatch SOURCES kernels.cpp
                                 ARCHS sse4.2 avx2 avx512)
  target_link_libraries(bench_contact_kernels PRIVATE bench_contact_kernels_dispatch)
endif()
peendem_add_bench(bench_contact_kernels --benchmark_min_time=0.05)
