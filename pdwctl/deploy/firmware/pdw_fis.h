/* pdwctl: the fuzzy policy in integers, as the TMS320LF2407A evaluates it.
 *
 * The reference for firmware: pdwctl's emulator (pdwctl/deploy/fixed.py) runs the same
 * arithmetic, and a test compiles this file and checks it against the emulator bit for bit.
 * With the tables of `pdwctl export --c-header controller.h`:
 *
 *     pdw_tables t = {pdwc_gait, pdwc_partition, pdwc_phi_hip, pdwc_k_hip, pdwc_phi_knee,
 *                     pdwc_rules};
 *     pdw_action(&t, phase, theta_q16, a);   (at each event C, M, F: phase 1, 2, 3)
 * C99, int16_t/int32_t only, no division by a variable in the rule loop, no floating point.
 *
 * Formats: the image's tables in Q10 (docs/protocol.md); the measured section state
 * (theta1, theta3, theta1_dot, theta3_dot) in 32-bit Q16; memberships and truth values in Q14
 * (16384 = 1). Rounding is "add half, shift right": it assumes >> of a negative int32_t is
 * arithmetic, as on the C2xx with sign extension (SXM) on and with gcc.
 */
#ifndef PDW_FIS_H
#define PDW_FIS_H

#include <stdint.h>

#define PDW_Q 10        /* tables and actuator settings */
#define PDW_Q_INPUT 16  /* the measured state */
#define PDW_Q_MU 14     /* memberships, truth values */

typedef struct {
    const int16_t (*gait)[10];      /* [3][10]: theta_p^d (4) then A_p^d (6), Q10 */
    const int16_t (*partition)[3];  /* [4][3]: triangle centres, Q10 */
    const int16_t *phi_hip;         /* local actions, Q10 */
    const int16_t *k_hip;
    const int16_t *phi_knee;
    const uint8_t (*rules)[3];      /* [81][3]: greedy local action index per output */
} pdw_tables;

/* The tables in RAM, as pdw_store_policy reads them from an image's records (about 360
 * bytes: the 2407A keeps them in SARAM). */
typedef struct pdw_policy_s {
    int16_t gait[3][10];
    int16_t partition[4][3];
    int16_t phi_hip[7];
    int16_t k_hip[7];
    int16_t phi_knee[3];
    uint8_t rules[81][3];
} pdw_policy;

/* A Q16 reading in Q10, rounded as the policy rounds (add half, shift), saturated to 16 bits:
 * how TELEMETRY reports the joints. */
int16_t pdw_q10_of_q16(int32_t x);

/* The pdw_tables view of a pdw_policy. */
void pdw_policy_tables(const pdw_policy *p, pdw_tables *t);

/* U (phi_hip, k_hip, phi_knee offsets, Q10) for the state measured at the event that starts
 * phase 1, 2 or 3. */
void pdw_offsets(const pdw_tables *t, int phase, const int32_t theta_q16[4], int16_t u[3]);

/* A = A_p^d + U (Q10): k1, k3, k4, phi1, phi3, phi4; swing-hip stiffness kept >= 0, every
 * setting saturated to int16_t. */
void pdw_action(const pdw_tables *t, int phase, const int32_t theta_q16[4], int16_t a[6]);

#endif /* PDW_FIS_H */
