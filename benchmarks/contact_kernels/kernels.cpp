// Kernel source of bench_contact_kernels' dispatched variants (BM_*_simd_dispatched): compiled
// once per architecture by peendem_add_dispatched_kernels (-DPEENDEM_KERNEL_DISPATCH=ON).
#include "peendem/contact/dispatch.hpp"

PEENDEM_DISPATCH_INSTANTIATE(peendem::HertzElastic, double, peendem::StoreAccess<double>)
PEENDEM_DISPATCH_INSTANTIATE(peendem::HertzTsuji, double, peendem::StoreAccess<double>)
PEENDEM_DISPATCH_INSTANTIATE(peendem::HertzMindlinTsuji, double, peendem::StoreAccess<double>)
PEENDEM_DISPATCH_INSTANTIATE(peendem::HertzTsuji, float, peendem::StoreAccess<float>)
PEENDEM_DISPATCH_INSTANTIATE(peendem::HertzMindlinTsuji, float, peendem::StoreAccess<float>)
