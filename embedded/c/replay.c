/* See replay.h. The body is written once, in replay_body.h, and instantiated for float
 * and double below. */
#include "replay.h"

#include <string.h>

void replay_put(const char *s) { replay_write(s); }

void replay_line(void) { replay_write("\n"); }

void replay_put_u32(uint32_t x) {
    char buf[11];
    int i = 10;
    buf[i] = '\0';
    do {
        buf[--i] = (char)('0' + x % 10u);
        x /= 10u;
    } while (x != 0u);
    replay_write(&buf[i]);
}

void replay_put_hex(uint64_t x) {
    char buf[19];
    int i = 18;
    buf[i] = '\0';
    do {
        buf[--i] = "0123456789abcdef"[x & 15u];
        x >>= 4;
    } while (x != 0u);
    buf[--i] = 'x';
    buf[--i] = '0';
    replay_write(&buf[i]);
}

/* A little-endian word of `n` (4 or 8) bytes. */
static uint64_t word(const uint8_t *b, size_t n) {
    uint64_t w = 0;
    for (size_t i = n; i-- > 0;) w = w << 8 | b[i];
    return w;
}

static float f32_of(const uint8_t *b) {
    uint32_t w = (uint32_t)word(b, 4);
    float x;
    memcpy(&x, &w, sizeof x);
    return x;
}

/* The status word of a record: adapting (bit 0), the position check (bits 1-3), the duty
 * check (bits 4-5), stale (bit 6), fault (bit 7), misses (bits 8-31, saturated). The
 * CLUTCH_POSITION_* and CLUTCH_DUTIES_* constants are the record's numbers. */
#define STATUS_WORD(e)                                                                     \
    ((uint32_t)(e)->adapting | (uint32_t)(e)->position << 1 | (uint32_t)(e)->duties << 4 | \
     (uint32_t)(e)->stale << 6 | (uint32_t)(e)->fault << 7 |                               \
     ((e)->misses < 0xffffffu ? (e)->misses : 0xffffffu) << 8)

static const char *const FIELD_NAMES[REPLAY_WORDS] = {
    "y_hat",       "v_hat",       "z_hat", "m_hat_a", "m_hat_b",      "p_hat_a",    "p_hat_b",
    "theta_hat_1", "theta_hat_2", "d_hat", "f_hat",   "c_supp_scale", "c_ex_scale", "status"};

/* Codes 0..8 (the status codes) seen in a run. */
#define CODES 9

static void put_codes(const char *name, const uint32_t *seen) {
    replay_put("CODES ");
    replay_put(name);
    for (int32_t c = 0; c < CODES; c++) {
        if (seen[c] == 0u) continue;
        replay_put(" ");
        replay_put(clutch_code_name(c));
        replay_put("=");
        replay_put_u32(seen[c]);
    }
    replay_line();
}

#define REAL float
#define SUFFIX(x) x##_f32
#define OBSERVER clutch_observer_t
#define ESTIMATE clutch_estimate_t
#define CONFIG clutch_config_t
#define CONFIG_DEFAULT clutch_config_default
#define CONFIG_PAPER clutch_config_paper
#define INIT clutch_observer_init
#define GET_ESTIMATE clutch_observer_estimate
#define WIDTH 4
#include "replay_body.h"
#undef REAL
#undef SUFFIX
#undef OBSERVER
#undef ESTIMATE
#undef CONFIG
#undef CONFIG_DEFAULT
#undef CONFIG_PAPER
#undef INIT
#undef GET_ESTIMATE
#undef WIDTH

#define REAL double
#define SUFFIX(x) x##_f64
#define OBSERVER clutch_observer_f64_t
#define ESTIMATE clutch_estimate_f64_t
#define CONFIG clutch_config_f64_t
#define CONFIG_DEFAULT clutch_config_default_f64
#define CONFIG_PAPER clutch_config_paper_f64
#define INIT clutch_observer_init_f64
#define GET_ESTIMATE clutch_observer_estimate_f64
#define WIDTH 8
#include "replay_body.h"
