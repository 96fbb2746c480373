/* ph_replay.c -- replay harness of the exported controller (not part of the library):
 * steps it over recorded readings, for timing (export verify) and instruction counts
 * (callgrind, `benchmarks/run.py`). */
#include <stdio.h>
#include <stdlib.h>
#include "pneuhaptic_ctrl.h"

/* cols: n rows of (time_s, now_s, z_mm, force_N, pressure_psi); duties [%] into out */
double ph_replay(const double *cols, long n, long reps, ph_real *out)
{
    pneuhaptic_state s;
    pneuhaptic_meas m;
    pneuhaptic_cmd c;
    double sum = 0.0;
    long r, k;
    for (r = 0; r < reps; r++) {
        pneuhaptic_init(&s);
        for (k = 0; k < n; k++) {
            const double *row = cols + 5 * k;
            m.seq = (uint32_t)k;
            m.time_s = row[0];
            m.now_s = row[1];
            m.z_mm = (ph_real)row[2];
            m.force_N = (ph_real)row[3];
            m.pressure_psi = (ph_real)row[4];
            pneuhaptic_step(&s, &m, &c);
            if (out != NULL) {
                out[2 * k] = c.duty_in_pct;
                out[2 * k + 1] = c.duty_out_pct;
            }
            sum += (double)c.duty_in_pct - (double)c.duty_out_pct;
        }
    }
    return sum;
}

#ifdef PH_REPLAY_MAIN
/* ph_replay FILE REPS: FILE holds float64 rows (time_s, now_s, z_mm, force_N, pressure_psi) */
int main(int argc, char **argv)
{
    FILE *fh;
    long n, size;
    double *cols;
    if (argc < 3 || (fh = fopen(argv[1], "rb")) == NULL) {
        fprintf(stderr, "usage: ph_replay FILE REPS\n");
        return 2;
    }
    fseek(fh, 0, SEEK_END);
    size = ftell(fh);
    fseek(fh, 0, SEEK_SET);
    n = size / (long)(5 * sizeof(double));
    cols = malloc((size_t)size);
    if (cols == NULL || fread(cols, sizeof(double), (size_t)(5 * n), fh) != (size_t)(5 * n)) {
        fprintf(stderr, "ph_replay: cannot read %s\n", argv[1]);
        return 2;
    }
    fclose(fh);
    printf("%ld steps, checksum %.17g\n", n * atol(argv[2]), ph_replay(cols, n, atol(argv[2]), NULL));
    free(cols);
    return 0;
}
#endif
