/* The paper's controller written by hand in C, double precision: the anchor a generated or
 * compiled step is measured against (bench/bench.py, section 6). Steps 1-9 of the
 * sliding-mode controller (paper eqs. 25-30, 35-36, 48, 50-54) with the reaction-force
 * observers, in the float reference's order of operations, so its DAC codes equal the
 * float reference's (bench.py checks them code by code before it reports the time).
 *
 * Usage: hand_step CONSTANTS CODES REPS -> "steps seconds checksum", and with REPS = 0 the
 * DAC codes of one pass, one "dac_m dac_s" line per step. CONSTANTS: one "name value" per
 * line (the graph's constants); CODES: one "code_m code_s" per line. */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef struct {
    double LSB_x, inv_Ts, c_v, gm_m, gm_s, c_z, inv_M_c, k_v, k_p, Ts, D, hm_m, hm_s;
    double f_max, inv_LSB_f, LSB_f;
} consts_t;

typedef struct {
    double x_m_prev, v_m_prev, f_m_prev, z_m_prev, x_s_prev, v_s_prev, f_s_prev, z_s_prev;
    double i_c_prev, i_d_prev;
    int primed;
} state_t;

static double dac(double f, double f_max, double inv_LSB_f)
{
    double c = f > f_max ? f_max : (f < -f_max ? -f_max : f); /* step 9 */
    double d = floor(inv_LSB_f * c + 0.5);
    return d > 32767.0 ? 32767.0 : (d < -32768.0 ? -32768.0 : d);
}

static void step(const consts_t *K, state_t *s, int cm, int cs, int *dm, int *ds)
{
    /* steps 1-2: positions, velocities (delta-form filters) */
    double x_m = K->LSB_x * (double)cm, x_s = K->LSB_x * (double)cs;
    if (!s->primed) {
        s->x_m_prev = x_m;
        s->x_s_prev = x_s;
        s->primed = 1;
    }
    double v_m = s->v_m_prev + K->c_v * (K->inv_Ts * (x_m - s->x_m_prev) - s->v_m_prev);
    double p_m = K->gm_m * v_m; /* step 3, eq. 54 */
    double z_m = s->z_m_prev + K->c_z * ((s->f_m_prev + p_m) - s->z_m_prev);
    double fh_hat = p_m - z_m;
    double v_s = s->v_s_prev + K->c_v * (K->inv_Ts * (x_s - s->x_s_prev) - s->v_s_prev);
    double p_s = K->gm_s * v_s;
    double z_s = s->z_s_prev + K->c_z * ((s->f_s_prev + p_s) - s->z_s_prev);
    double fe_hat = z_s - p_s;
    /* step 4: modes (eqs. 25-30) */
    double y_d = x_m - x_s, dy_c = v_m + v_s, dy_d = v_m - v_s;
    /* step 5: equivalent controls (eqs. 35-36, 48) */
    double ueq_c = K->inv_M_c * (fh_hat - fe_hat);
    double ueq_d = -(K->k_v * dy_d + K->k_p * y_d);
    /* step 6: integrators; eqs. 50-51: the sliding-mode law */
    double i_c = s->i_c_prev + K->Ts * ueq_c, i_d = s->i_d_prev + K->Ts * ueq_d;
    double u_c = ueq_c + K->D * (i_c - dy_c), u_d = ueq_d + K->D * (i_d - dy_d);
    /* eq. 52: motor forces, step 9: saturation and DAC */
    double d_m = dac(K->hm_m * (u_c + u_d), K->f_max, K->inv_LSB_f);
    double d_s = dac(K->hm_s * (u_c - u_d), K->f_max, K->inv_LSB_f);
    s->x_m_prev = x_m;
    s->v_m_prev = v_m;
    s->f_m_prev = K->LSB_f * d_m;
    s->z_m_prev = z_m;
    s->x_s_prev = x_s;
    s->v_s_prev = v_s;
    s->f_s_prev = K->LSB_f * d_s;
    s->z_s_prev = z_s;
    s->i_c_prev = i_c;
    s->i_d_prev = i_d;
    *dm = (int)d_m;
    *ds = (int)d_s;
}

static int read_consts(const char *path, consts_t *K)
{
    static const char *names[] = {"LSB_x", "inv_Ts", "c_v", "gm_m", "gm_s", "c_z", "inv_M_c",
                                  "k_v", "k_p", "Ts", "D", "hm_m", "hm_s", "f_max",
                                  "inv_LSB_f", "LSB_f"};
    double *slots[] = {&K->LSB_x, &K->inv_Ts, &K->c_v, &K->gm_m, &K->gm_s, &K->c_z,
                       &K->inv_M_c, &K->k_v, &K->k_p, &K->Ts, &K->D, &K->hm_m, &K->hm_s,
                       &K->f_max, &K->inv_LSB_f, &K->LSB_f};
    char name[64];
    double v;
    int found = 0;
    FILE *f = fopen(path, "r");
    if (!f)
        return -1;
    while (fscanf(f, "%63s %lf", name, &v) == 2)
        for (int i = 0; i < 16; i++)
            if (strcmp(name, names[i]) == 0) {
                *slots[i] = v;
                found |= 1 << i;
            }
    fclose(f);
    return found == 0xFFFF ? 0 : -1;
}

int main(int argc, char **argv)
{
    static int cm[1 << 18], cs[1 << 18];
    consts_t K;
    state_t s;
    long n = 0, reps, acc = 0;
    int dm, ds;
    struct timespec t0, t1;
    FILE *f;
    if (argc != 4 || read_consts(argv[1], &K) != 0 || !(f = fopen(argv[2], "r"))) {
        fprintf(stderr, "usage: hand_step CONSTANTS CODES REPS (every constant named)\n");
        return 2;
    }
    while (n < (1 << 18) && fscanf(f, "%d %d", &cm[n], &cs[n]) == 2)
        n++;
    fclose(f);
    reps = atol(argv[3]);
    memset(&s, 0, sizeof s);
    if (reps == 0) {
        for (long k = 0; k < n; k++) {
            step(&K, &s, cm[k], cs[k], &dm, &ds);
            printf("%d %d\n", dm, ds);
        }
        return 0;
    }
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long r = 0; r < reps; r++) {
        memset(&s, 0, sizeof s);
        for (long k = 0; k < n; k++) {
            step(&K, &s, cm[k], cs[k], &dm, &ds);
            acc += dm ^ ds;
        }
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("%ld %.9f %ld\n", n * reps,
           (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec), acc);
    return 0;
}
