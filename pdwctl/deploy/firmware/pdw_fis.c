/* pdwctl: the fuzzy policy in integers (see pdw_fis.h). */
#include "pdw_fis.h"

#define MU_ONE ((int32_t)1 << PDW_Q_MU)
#define SHIFT (PDW_Q_INPUT - PDW_Q)

static int32_t rshift_round(int32_t x, int bits)
{
    return (x + ((int32_t)1 << (bits - 1))) >> bits;
}

static int16_t saturate16(int32_t x)
{
    return (int16_t)(x > 32767 ? 32767 : (x < -32768 ? -32768 : x));
}

/* Q14 degrees (low, zero, high) of the error target - measured in a strong partition whose
 * centres c are Q10, the error at the input's scale. The measured value is clamped before the
 * subtraction so that no int32_t overflows; that equals clamping the error to [c0, c2]. */
static void memberships(int32_t target, int32_t measured, const int16_t c[3], int32_t mu[3])
{
    int32_t c0 = (int32_t)c[0] << SHIFT, c1 = (int32_t)c[1] << SHIFT, c2 = (int32_t)c[2] << SHIFT;
    int32_t lo = target - c2, hi = target - c0, e, d;
    if (measured < lo) measured = lo;
    if (measured > hi) measured = hi;
    e = target - measured;
    if (e <= c1) {
        d = c1 - c0;
        mu[0] = ((c1 - e) * MU_ONE + d / 2) / d;
        mu[1] = MU_ONE - mu[0];
        mu[2] = 0;
    } else {
        d = c2 - c1;
        mu[2] = ((e - c1) * MU_ONE + d / 2) / d;
        mu[1] = MU_ONE - mu[2];
        mu[0] = 0;
    }
}

void pdw_offsets(const pdw_tables *t, int phase, const int32_t theta_q16[4], int16_t u[3])
{
    int32_t mu[4][3], acc[3] = {0, 0, 0};
    const int16_t *values[3];
    int i, m0, m1, m2, m3, k;
    values[0] = t->phi_hip;
    values[1] = t->k_hip;
    values[2] = t->phi_knee;
    for (i = 0; i < 4; i++)
        memberships((int32_t)t->gait[phase - 1][i] << SHIFT, theta_q16[i], t->partition[i], mu[i]);
    for (m0 = 0; m0 < 3; m0++)
        for (m1 = 0; m1 < 3; m1++) {
            int32_t a01 = rshift_round(mu[0][m0] * mu[1][m1], PDW_Q_MU);
            if (!a01) continue;
            for (m2 = 0; m2 < 3; m2++) {
                int32_t a012 = rshift_round(a01 * mu[2][m2], PDW_Q_MU);
                if (!a012) continue;
                for (m3 = 0; m3 < 3; m3++) {
                    int32_t alpha = rshift_round(a012 * mu[3][m3], PDW_Q_MU);
                    int rule = m0 * 27 + m1 * 9 + m2 * 3 + m3;
                    if (!alpha) continue;
                    for (k = 0; k < 3; k++)
                        acc[k] += alpha * values[k][t->rules[rule][k]];
                }
            }
        }
    for (k = 0; k < 3; k++)
        u[k] = saturate16(rshift_round(acc[k], PDW_Q_MU));
}

void pdw_action(const pdw_tables *t, int phase, const int32_t theta_q16[4], int16_t a[6])
{
    int16_t u[3];
    int32_t k3;
    int i;
    pdw_offsets(t, phase, theta_q16, u);
    for (i = 0; i < 6; i++)
        a[i] = t->gait[phase - 1][4 + i];
    a[4] = saturate16((int32_t)a[4] + u[0]);
    k3 = (int32_t)a[1] + u[1];
    a[1] = saturate16(k3 < 0 ? 0 : k3);
    a[5] = saturate16((int32_t)a[5] + u[2]);
}

int16_t pdw_q10_of_q16(int32_t x)
{
    return saturate16(rshift_round(x, SHIFT));
}

void pdw_policy_tables(const pdw_policy *p, pdw_tables *t)
{
    t->gait = p->gait;
    t->partition = p->partition;
    t->phi_hip = p->phi_hip;
    t->k_hip = p->k_hip;
    t->phi_knee = p->phi_knee;
    t->rules = p->rules;
}
