/*
 * Test harness for the fixed-point reference controller: reads input sequences
 * from a binary file and writes the controller outputs, for
 * tests/test_firmware_fixed.py.
 *
 * input  (little-endian): uint32 n_seq, uint32 n_steps;
 *        per sequence: uint32 counts0, int32 integrator0_q,
 *                      n_steps x uint32 counts, n_steps x int32 omega_ref_q
 * output: per sequence, n_steps x (int32 v_x_q, int32 v_y_q, int32 v_q_q)
 */
#include <stdio.h>
#include <stdlib.h>

#include "pad_controller_q.h"

static int read_exact(FILE *f, void *buf, size_t size, size_t n)
{
    return fread(buf, size, n, f) == n;
}

int main(int argc, char **argv)
{
    FILE *fin, *fout;
    uint32_t head[2], counts0, seq, i;
    int32_t integ0;
    uint32_t *counts;
    int32_t *omega_ref, *out;
    pad_ctrl_q_state_t st;
    pad_ctrl_q_output_t o;

    if (argc != 3) {
        fprintf(stderr, "usage: harness_q INPUT OUTPUT\n");
        return 2;
    }
    fin = fopen(argv[1], "rb");
    fout = fopen(argv[2], "wb");
    if (!fin || !fout || !read_exact(fin, head, sizeof head[0], 2)) {
        fprintf(stderr, "harness_q: cannot open or read files\n");
        return 2;
    }
    counts = (uint32_t *)malloc(head[1] * sizeof *counts);
    omega_ref = (int32_t *)malloc(head[1] * sizeof *omega_ref);
    out = (int32_t *)malloc(3u * head[1] * sizeof *out);
    if (!counts || !omega_ref || !out) {
        fprintf(stderr, "harness_q: out of memory\n");
        return 2;
    }
    for (seq = 0; seq < head[0]; ++seq) {
        if (!read_exact(fin, &counts0, sizeof counts0, 1) ||
            !read_exact(fin, &integ0, sizeof integ0, 1) ||
            !read_exact(fin, counts, sizeof *counts, head[1]) ||
            !read_exact(fin, omega_ref, sizeof *omega_ref, head[1])) {
            fprintf(stderr, "harness_q: short input\n");
            return 2;
        }
        pad_ctrl_q_init(&st, counts0, integ0);
        for (i = 0; i < head[1]; ++i) {
            pad_ctrl_q_step(&st, counts[i], omega_ref[i], &o);
            out[3u * i] = o.v_x_q;
            out[3u * i + 1u] = o.v_y_q;
            out[3u * i + 2u] = o.v_q_q;
        }
        if (fwrite(out, sizeof *out, 3u * head[1], fout) != 3u * head[1]) {
            fprintf(stderr, "harness_q: cannot write output\n");
            return 2;
        }
    }
    free(counts);
    free(omega_ref);
    free(out);
    fclose(fin);
    return fclose(fout) == 0 ? 0 : 2;
}
