#pragma once
// The process's allocator policy for the pipeline's large arrays.

namespace strata {

/// Keeps memory the process frees for its own later allocations instead of giving it back to
/// the kernel: glibc serves every block above 32 MiB by a fresh mmap and unmaps it on free, so
/// each of the pipeline's large arrays (the FFT field, the cut lattice's springs, the adjacency,
/// the multigrid levels) would be page-faulted and zeroed anew.  On these virtual machines a page
/// fault is expensive: for the cranium CT this cut the pipeline from 21.5 s to 17.6 s (system
/// time 5.9 s -> 2.4 s) for 20 % more peak resident memory (1.40 -> 1.70 GB).  Call it at the
/// start of a program (the strata tool and the benchmarks do); a library never changes it by
/// itself.  No effect on results; a no-op where the allocator is not glibc's.
void keep_freed_memory();

}  // namespace strata
