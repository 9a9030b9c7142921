/*
 * softreach: a structured solver for Ipopt's KKT systems, reached by interposing MUMPS's C entry
 * point `dmumps_c`.
 *
 * Debian's Ipopt 3.11 can only factorize its KKT matrix with MUMPS (the C interface offers no
 * other linear solver), and it calls MUMPS through the dynamic symbol `dmumps_c`. Binaries built
 * by this package define `dmumps_c` here and export it (build.rs passes
 * `-Wl,--export-dynamic-symbol=dmumps_c`), so the dynamic linker binds Ipopt's calls to it. Every
 * call is first offered to Rust (`softreach_kkt_hook`, src/nlp/ipopt/kkt/hook.rs): for the KKT
 * matrix of a registered ray problem Rust does the analysis, factorization and solves itself;
 * anything else (other problems, other MUMPS users, and the cases Rust declines) goes to the real
 * `dmumps_c` of libdmumps_seq, found with dlsym(RTLD_NEXT).
 *
 * The struct layout is the one of the installed MUMPS headers (5.5 on Debian 12), which is what
 * Debian's Ipopt was built against; only documented fields are touched.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include <dmumps_c.h>

/* Rust's answer for one call. */
enum {
    SOFTREACH_FORWARD = 0,          /* pass the call to MUMPS unchanged */
    SOFTREACH_HANDLED = 1,          /* Rust did the job; copy its outputs */
    SOFTREACH_ANALYSE_FORWARD = 2   /* run MUMPS's analysis (job 1) first, then forward */
};

extern int softreach_kkt_hook(uintptr_t instance, int job, int n, int64_t nz, const int *irn,
                              const int *jcn, const double *a, double *rhs, double pivtol,
                              int *info1, int *negative_pivots);

typedef void (*dmumps_fn)(DMUMPS_STRUC_C *);

static dmumps_fn real_dmumps(void)
{
    static dmumps_fn real = NULL;
    if (real == NULL) {
        real = (dmumps_fn)dlsym(RTLD_NEXT, "dmumps_c");
        if (real == NULL) {
            fprintf(stderr, "softreach: cannot find MUMPS's dmumps_c: %s\n", dlerror());
            abort();
        }
    }
    return real;
}

void dmumps_c(DMUMPS_STRUC_C *id)
{
    int64_t nz = id->nz != 0 ? (int64_t)id->nz : (int64_t)id->nnz;
    int info1 = 0;
    int negative = 0;
    int action = softreach_kkt_hook((uintptr_t)id, id->job, id->n, nz, id->irn, id->jcn, id->a,
                                    id->rhs, id->cntl[0], &info1, &negative);
    if (action == SOFTREACH_HANDLED) {
        id->info[0] = info1;
        id->infog[0] = info1;
        id->info[1] = 0;
        id->infog[1] = 0;
        if (id->job == 2) {
            id->infog[11] = negative; /* INFOG(12): negative pivots = negative eigenvalues */
            id->infog[27] = 0;        /* INFOG(28): null pivots */
            id->info[8] = 0;
            id->info[9] = 0;
        }
        if (id->job == 1) {
            id->infog[6] = 0;  /* INFOG(7): ordering used (reported by Ipopt only) */
            id->infog[22] = 0; /* INFOG(23): permuting scaling used */
        }
        return;
    }
    if (action == SOFTREACH_ANALYSE_FORWARD) {
        int job = id->job;
        id->job = 1;
        real_dmumps()(id);
        id->job = job;
        if (id->info[0] < 0) {
            return;
        }
    }
    real_dmumps()(id);
}


/* Referenced from Rust (which also keeps this object in every binary that links softreach).
 * 1 when the process's global symbol lookup (which is how Ipopt's call is bound) finds this
 * definition of dmumps_c, i.e. the running binary exports it. */
int softreach_kkt_hook_active(void)
{
    void *global = dlsym(RTLD_DEFAULT, "dmumps_c");
    return global == (void *)&dmumps_c;
}
