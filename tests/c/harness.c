/*
 * Test harness for the reference controllers: reads input sequences from a
 * binary file and writes the controller outputs, for tests/test_firmware_c.py
 * (float32) and, compiled with -DPAD_HARNESS_Q, tests/test_firmware_fixed.py
 * (fixed point: every value below is then an int32 in the header's Q format).
 *
 * input  (little-endian): uint32 n_seq, uint32 n_steps;
 *        per sequence: uint32 counts0, value integrator0,
 *                      n_steps x uint32 counts, n_steps x value omega_ref
 * output: per sequence, n_steps x (value v_x, value v_y, value v_q)
 *
 * Every CLEAR_EVERY steps the faults are cleared (firmware_support.CLEAR_EVERY), so that
 * the fault paths and the recovery from them alternate.
 */
#define CLEAR_EVERY 251u
#include <stdio.h>
#include <stdlib.h>

#ifdef PAD_HARNESS_Q
#include "pad_controller_q.h"
typedef int32_t value_t;
typedef pad_ctrl_q_state_t state_t;
typedef pad_ctrl_q_output_t output_t;
#define CTRL_INIT pad_ctrl_q_init
#define CTRL_STEP pad_ctrl_q_step
#define CTRL_CLEAR pad_ctrl_q_clear_fault
#define OUT_X(o) ((o).v_x_q)
#define OUT_Y(o) ((o).v_y_q)
#define OUT_Q(o) ((o).v_q_q)
#else
#include "pad_controller.h"
typedef float value_t;
typedef pad_ctrl_state_t state_t;
typedef pad_ctrl_output_t output_t;
#define CTRL_INIT pad_ctrl_init
#define CTRL_STEP pad_ctrl_step
#define CTRL_CLEAR pad_ctrl_clear_fault
#define OUT_X(o) ((o).v_x_v)
#define OUT_Y(o) ((o).v_y_v)
#define OUT_Q(o) ((o).v_q_v)
#endif

static int read_exact(FILE *f, void *buf, size_t size, size_t n)
{
    return fread(buf, size, n, f) == n;
}

int main(int argc, char **argv)
{
    FILE *fin, *fout;
    uint32_t head[2], counts0, seq, i;
    int32_t pos0;
    value_t integ0;
    uint32_t *counts;
    value_t *omega_ref, *out;
    state_t st;
    output_t o;

    if (argc != 3) {
        fprintf(stderr, "usage: harness INPUT OUTPUT\n");
        return 2;
    }
    fin = fopen(argv[1], "rb");
    fout = fopen(argv[2], "wb");
    if (!fin || !fout || !read_exact(fin, head, sizeof head[0], 2)) {
        fprintf(stderr, "harness: cannot open or read files\n");
        return 2;
    }
    counts = (uint32_t *)malloc(head[1] * sizeof *counts);
    omega_ref = (value_t *)malloc(head[1] * sizeof *omega_ref);
    out = (value_t *)malloc(3u * head[1] * sizeof *out);
    if (!counts || !omega_ref || !out) {
        fprintf(stderr, "harness: out of memory\n");
        return 2;
    }
    for (seq = 0; seq < head[0]; ++seq) {
        if (!read_exact(fin, &counts0, sizeof counts0, 1) ||
            !read_exact(fin, &integ0, sizeof integ0, 1) ||
            !read_exact(fin, counts, sizeof *counts, head[1]) ||
            !read_exact(fin, omega_ref, sizeof *omega_ref, head[1])) {
            fprintf(stderr, "harness: short input\n");
            return 2;
        }
        /* the position since power-up: the counter reading as a signed int32 */
        pos0 = (counts0 <= 0x7FFFFFFFUL) ? (int32_t)counts0 : -(int32_t)(~counts0) - 1;
        CTRL_INIT(&st, counts0, pos0, integ0);
        for (i = 0; i < head[1]; ++i) {
            CTRL_STEP(&st, counts[i], omega_ref[i], &o);
            out[3u * i] = OUT_X(o);
            out[3u * i + 1u] = OUT_Y(o);
            out[3u * i + 2u] = OUT_Q(o);
            if ((i + 1u) % CLEAR_EVERY == 0u) {
                (void)CTRL_CLEAR(&st);
            }
        }
        if (fwrite(out, sizeof *out, 3u * head[1], fout) != 3u * head[1]) {
            fprintf(stderr, "harness: cannot write output\n");
            return 2;
        }
    }
    free(counts);
    free(omega_ref);
    free(out);
    fclose(fin);
    return fclose(fout) == 0 ? 0 : 2;
}
