/* The host test of the C interface (x86-64, against the host static library; run by
 * scripts/ffi.sh):
 *   host DATA_DIR
 * replays DATA_DIR/samples.bin through the float and double observers of both orders and
 * compares every estimate bit for bit with DATA_DIR/expected-*.bin (the host Rust run
 * embedded/gen writes), then feeds every kind of bad input and checks its code. Prints
 * one line per check and `N passed, M failed`; exits non-zero on any failure. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "clutch_observer.h"
#include "replay.h"

_Static_assert(sizeof(clutch_observer_t) == CLUTCH_OBSERVER_SIZE, "observer size");
_Static_assert(_Alignof(clutch_observer_t) == CLUTCH_OBSERVER_ALIGN, "observer alignment");
_Static_assert(sizeof(clutch_observer_f64_t) == CLUTCH_OBSERVER_F64_SIZE, "f64 observer size");
_Static_assert(sizeof(clutch_state_t) == CLUTCH_STATE_SIZE, "state size");
_Static_assert(_Alignof(clutch_state_t) == CLUTCH_STATE_ALIGN, "state alignment");
_Static_assert(sizeof(clutch_state_f64_t) == CLUTCH_STATE_F64_SIZE, "f64 state size");

void replay_write(const char *s) { fputs(s, stdout); }

uint32_t replay_update_f32(clutch_observer_t *obs, const float s[3], clutch_estimate_t *est, clutch_code_t *code) {
    *code = clutch_observer_update(obs, s[0], s[1], s[2], est);
    return 0;
}

uint32_t replay_update_f64(clutch_observer_f64_t *obs, const double s[3], clutch_estimate_f64_t *est,
                           clutch_code_t *code) {
    *code = clutch_observer_update_f64(obs, s[0], s[1], s[2], est);
    return 0;
}

static int passed, failed;

static void check(int ok, const char *what) {
    printf("%s %s\n", ok ? "ok  " : "FAIL", what);
    if (ok) passed++;
    else failed++;
}

/* `code` is `want`; prints both names. */
static void expect(clutch_code_t code, clutch_code_t want, const char *what) {
    char line[200];
    snprintf(line, sizeof line, "%s: %s (want %s)", what, clutch_code_name(code), clutch_code_name(want));
    check(code == want, line);
}

static uint8_t *slurp(const char *dir, const char *file, size_t *len) {
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", dir, file);
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "cannot open %s (generate the data: scripts/embedded.sh, or `cargo gen` in embedded/)\n", path);
        exit(2);
    }
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    uint8_t *b = malloc((size_t)n);
    if (!b || fread(b, 1, (size_t)n, f) != (size_t)n) {
        fprintf(stderr, "cannot read %s\n", path);
        exit(2);
    }
    fclose(f);
    *len = (size_t)n;
    return b;
}

/* Every field equal, bit for bit (not the struct's padding). */
static int same_estimate(const clutch_estimate_t *a, const clutch_estimate_t *b) {
    uint64_t wa[REPLAY_WORDS], wb[REPLAY_WORDS];
    replay_words_f32(a, wa);
    replay_words_f32(b, wb);
    return memcmp(wa, wb, sizeof wa) == 0;
}

static int finite_estimate(const clutch_estimate_t *e) {
    const float x[] = {e->y_hat,        e->v_hat, e->z_hat, e->m_hat_a,    e->m_hat_b,   e->p_hat_a, e->p_hat_b,
                       e->theta_hat[0], e->theta_hat[1], e->d_hat, e->f_hat, e->c_scale[0], e->c_scale[1]};
    for (size_t i = 0; i < sizeof x / sizeof x[0]; i++)
        if (!isfinite(x[i])) return 0;
    return 1;
}

static void replays(const char *dir) {
    size_t ns;
    const uint8_t *samples = slurp(dir, "samples.bin", &ns);
    struct {
        const char *name, *file;
        uint32_t order;
        int f64;
    } runs[] = {{"c-host-full", "expected-full.bin", CLUTCH_ORDER_FULL, 0},
                {"c-host-reduced", "expected-reduced.bin", CLUTCH_ORDER_REDUCED, 0},
                {"c-host-full-f64", "expected-full-f64.bin", CLUTCH_ORDER_FULL, 1},
                {"c-host-reduced-f64", "expected-reduced-f64.bin", CLUTCH_ORDER_REDUCED, 1}};
    for (size_t i = 0; i < sizeof runs / sizeof runs[0]; i++) {
        size_t ne;
        const uint8_t *expected = slurp(dir, runs[i].file, &ne);
        replay_run run = {runs[i].name, CLUTCH_BASE_DEFAULT, runs[i].order, samples, ns, expected, ne};
        char what[100];
        snprintf(what, sizeof what, "%s: every estimate bit-identical to the Rust host run", runs[i].name);
        check(runs[i].f64 ? replay_f64(&run) : replay_f32(&run), what);
    }
}

static void configurations(void) {
    clutch_config_t d, c;
    expect(clutch_config_default(&d), CLUTCH_OK, "default configuration");
    expect(clutch_config_check(&d), CLUTCH_OK, "the default passes its check");
    check(d.base == CLUTCH_BASE_DEFAULT && d.order == CLUTCH_ORDER_FULL && d.substeps == 5 &&
              d.sample_period == 1e-3f && d.theta0[0] == 10.0f && d.d0 == 50.0f && d.l_v == 2000.0f,
          "the default's C settings");
    expect(clutch_config_paper(&c), CLUTCH_OK, "paper configuration");
    check(c.base == CLUTCH_BASE_PAPER && c.substeps == 10, "the paper's base and its ten sub-steps");
    expect(clutch_config_check(&c), CLUTCH_OK, "the paper's passes its check");

    c = d, c.base = 2;
    expect(clutch_config_check(&c), CLUTCH_ERR_UNKNOWN_CHOICE, "base 2");
    c = d, c.order = 2;
    expect(clutch_config_check(&c), CLUTCH_ERR_UNKNOWN_CHOICE, "order 2");
    c = d, c.substeps = 0;
    expect(clutch_config_check(&c), CLUTCH_ERR_OUT_OF_RANGE, "0 sub-steps");
    c = d, c.substeps = 70000;
    expect(clutch_config_check(&c), CLUTCH_ERR_OUT_OF_RANGE, "70000 sub-steps");
    c = d, c.sample_period = NAN;
    expect(clutch_config_check(&c), CLUTCH_ERR_OUT_OF_RANGE, "a NaN sample period");
    c = d, c.sample_period = 2.0f;
    expect(clutch_config_check(&c), CLUTCH_ERR_OUT_OF_RANGE, "a 2 s sample period");
    c = d, c.l_y = -1.0f;
    expect(clutch_config_check(&c), CLUTCH_ERR_GAIN, "a negative l_y");
    c = d, c.gamma_d = 0.0f;
    expect(clutch_config_check(&c), CLUTCH_ERR_GAIN, "gamma_d 0");
    c = d, c.gamma[0][1] = 0.05f;
    expect(clutch_config_check(&c), CLUTCH_ERR_GAMMA_NOT_POSITIVE_DEFINITE, "an asymmetric gamma");
    c = d, c.l_y = 1e5f;
    expect(clutch_config_check(&c), CLUTCH_ERR_EULER_UNSTABLE, "l_y 1e5 at 0.2 ms sub-steps");
    c = d, c.theta0[1] = 1e9f;
    expect(clutch_config_check(&c), CLUTCH_ERR_INITIAL_OUTSIDE_BOX, "theta0 outside the projection box");
    expect(clutch_config_check(NULL), CLUTCH_ERR_NULL, "check(NULL)");
    expect(clutch_config_default(NULL), CLUTCH_ERR_NULL, "default(NULL)");
    expect(clutch_config_paper_f64(NULL), CLUTCH_ERR_NULL, "paper_f64(NULL)");
    /* A pointer off its alignment by one float (only passed, never dereferenced). */
    static float buf[sizeof(clutch_config_f64_t) / sizeof(float) + 2];
    expect(clutch_config_default_f64((clutch_config_f64_t *)(void *)&buf[1]), CLUTCH_ERR_MISALIGNED,
           "a misaligned double configuration");

    clutch_config_f64_t d64;
    expect(clutch_config_default_f64(&d64), CLUTCH_OK, "default double configuration");
    d64.substeps = 2000;
    expect(clutch_config_check_f64(&d64), CLUTCH_ERR_OUT_OF_RANGE, "2000 sub-steps in double");
}

static void bad_samples(void) {
    static clutch_observer_t obs, zeroed; /* static: zeroed, never initialised */
    static clutch_observer_t other;
    clutch_config_t cfg;
    clutch_estimate_t e, before;
    clutch_config_default(&cfg);

    expect(clutch_observer_update(&zeroed, 0.0f, 0.0f, 0.0f, &e), CLUTCH_ERR_NOT_INITIALISED,
           "update of a zeroed observer");
    expect(clutch_observer_estimate(&zeroed, &e), CLUTCH_ERR_NOT_INITIALISED, "estimate of a zeroed observer");
    expect(clutch_observer_init(NULL, &cfg, 0.0f, 0.0f, 0.0f), CLUTCH_ERR_NULL, "init(NULL observer)");
    expect(clutch_observer_init(&obs, NULL, 0.0f, 0.0f, 0.0f), CLUTCH_ERR_NULL, "init(NULL configuration)");
    expect(clutch_observer_init(&obs, &cfg, NAN, 0.0f, 0.0f), CLUTCH_ERR_FIRST_SAMPLE, "init at a NaN position");
    expect(clutch_observer_update(&obs, 0.0f, 0.0f, 0.0f, &e), CLUTCH_ERR_NOT_INITIALISED,
           "update after a failed init");
    expect(clutch_observer_init(&obs, &cfg, 0.05f, 0.0f, 0.0f), CLUTCH_ERR_FIRST_SAMPLE, "init at 50 mm");
    clutch_config_t bad = cfg;
    bad.l_y = -1.0f;
    expect(clutch_observer_init(&obs, &bad, 0.0f, 0.0f, 0.0f), CLUTCH_ERR_GAIN, "init with a negative gain");

    expect(clutch_observer_init(&obs, &cfg, 0.0f, 0.0f, 0.0f), CLUTCH_OK, "init at 0 mm (the rest position: with the valves closed the prediction stays there)");
    expect(clutch_observer_update(NULL, 0.0f, 0.0f, 0.0f, &e), CLUTCH_ERR_NULL, "update(NULL observer)");
    expect(clutch_observer_estimate(&obs, &before), CLUTCH_OK, "estimate after init");
    expect(clutch_observer_update(&obs, 0.0f, 0.0f, 0.0f, NULL), CLUTCH_ERR_NULL, "update(NULL estimate)");
    expect(clutch_observer_estimate(&obs, &e), CLUTCH_OK, "estimate after the refused update");
    check(same_estimate(&e, &before), "a refused update leaves the observer as it was");
    expect(clutch_observer_update((clutch_observer_t *)(void *)((char *)&other + 4), 0.0f, 0.0f, 0.0f, &e),
           CLUTCH_ERR_MISALIGNED, "update of a misaligned observer");

    expect(clutch_observer_update(&obs, 0.0f, 0.0f, 0.0f, &e), CLUTCH_OK, "a good sample (valves closed)");
    expect(clutch_observer_update(&obs, NAN, 0.0f, 0.0f, &e), CLUTCH_REJECTED_NON_FINITE, "a NaN position");
    check(finite_estimate(&e) && e.position == CLUTCH_POSITION_NON_FINITE && e.misses == 1,
          "after a NaN position: a finite estimate, the miss counted");
    expect(clutch_observer_update(&obs, INFINITY, 0.0f, 0.0f, &e), CLUTCH_REJECTED_NON_FINITE,
           "an infinite position");
    expect(clutch_observer_update(&obs, 0.5f, 0.0f, 0.0f, &e), CLUTCH_REJECTED_OUT_OF_RANGE, "a position of 0.5 m");
    expect(clutch_observer_update(&obs, 0.0f, 0.0f, 0.0f, &e), CLUTCH_OK, "back to good samples");
    expect(clutch_observer_update(&obs, 7e-3f, 0.0f, 0.0f, &e), CLUTCH_REJECTED_JUMP, "a 7 mm jump");
    expect(clutch_observer_update(&obs, 0.0f, 1.5f, 0.0f, &e), CLUTCH_DUTY_CLAMPED, "a supply duty of 1.5");
    check(e.duties == CLUTCH_DUTIES_CLAMPED, "the clamped duty in the estimate");
    expect(clutch_observer_update(&obs, 0.0f, 0.0f, -0.5f, &e), CLUTCH_DUTY_CLAMPED, "an exhaust duty of -0.5");
    expect(clutch_observer_update(&obs, 0.0f, NAN, 0.0f, &e), CLUTCH_DUTY_NON_FINITE, "a NaN supply duty");
    expect(clutch_observer_update(&obs, 0.0f, 0.0f, -INFINITY, &e), CLUTCH_DUTY_NON_FINITE,
           "an infinite exhaust duty");
    clutch_code_t code = CLUTCH_OK;
    for (int k = 0; k < 20; k++) code = clutch_observer_update(&obs, NAN, 0.0f, 0.0f, &e);
    expect(code, CLUTCH_STALE, "20 NaN positions in a row");
    check(e.stale && finite_estimate(&e), "a stale, finite estimate");
    expect(clutch_observer_update(&obs, 4e-3f, 0.0f, 0.0f, &e), CLUTCH_REANCHORED, "the next good position");
    check(finite_estimate(&e) && e.y_hat == 4e-3f, "re-anchored at the new position");
}

static void save_restore(void) {
    static clutch_observer_t a, b, zeroed;
    static clutch_state_t saved, blank;
    clutch_config_t cfg;
    clutch_config_default(&cfg);
    expect(clutch_observer_init(&a, &cfg, 1e-3f, 0.0f, 0.0f), CLUTCH_OK, "init for save and restore");
    clutch_estimate_t e;
    for (int k = 1; k <= 500; k++) clutch_observer_update(&a, 1e-3f + 1e-5f * (float)(k % 300), 0.6f, 0.0f, &e);
    expect(clutch_observer_save(&zeroed, &saved), CLUTCH_ERR_NOT_INITIALISED, "save of a zeroed observer");
    expect(clutch_observer_save(&a, NULL), CLUTCH_ERR_NULL, "save(NULL state)");
    expect(clutch_observer_save(&a, &saved), CLUTCH_OK, "save");
    clutch_estimate_t first[300], again;
    for (int k = 0; k < 300; k++) clutch_observer_update(&a, 2e-3f + 1e-5f * (float)k, 0.2f, 0.1f, &first[k]);
    expect(clutch_observer_restore(&a, &blank), CLUTCH_ERR_STATE_MISMATCH, "restore of a zeroed state");
    expect(clutch_observer_restore(&a, &saved), CLUTCH_OK, "restore");
    int same = 1;
    for (int k = 0; k < 300; k++) {
        clutch_observer_update(&a, 2e-3f + 1e-5f * (float)k, 0.2f, 0.1f, &again);
        same &= same_estimate(&again, &first[k]);
    }
    check(same, "after restore, the same 300 estimates bit for bit");

    /* Into another observer: the same configuration is accepted, another is not. */
    expect(clutch_observer_init(&b, &cfg, 0.0f, 0.0f, 0.0f), CLUTCH_OK, "a second observer");
    expect(clutch_observer_restore(&b, &saved), CLUTCH_OK, "restore into an observer of the same configuration");
    clutch_observer_update(&b, 2e-3f, 0.2f, 0.1f, &again);
    check(same_estimate(&again, &first[0]), "it continues as the first did");
    clutch_config_t other = cfg;
    other.l_v = 2500.0f;
    expect(clutch_observer_init(&b, &other, 0.0f, 0.0f, 0.0f), CLUTCH_OK, "an observer of another configuration");
    expect(clutch_observer_restore(&b, &saved), CLUTCH_ERR_STATE_MISMATCH, "restore into it");
    expect(clutch_observer_restore(&zeroed, &saved), CLUTCH_ERR_NOT_INITIALISED, "restore into a zeroed observer");
    expect(clutch_observer_restore(&b, NULL), CLUTCH_ERR_NULL, "restore(NULL state)");

    static clutch_observer_f64_t d;
    static clutch_state_f64_t s64;
    clutch_config_f64_t c64;
    clutch_config_default_f64(&c64);
    expect(clutch_observer_init_f64(&d, &c64, 1e-3, 0.0, 0.0), CLUTCH_OK, "init in double");
    clutch_estimate_f64_t e64;
    expect(clutch_observer_update_f64(&d, NAN, 0.5, 0.0, &e64), CLUTCH_REJECTED_NON_FINITE, "a NaN position in double");
    expect(clutch_observer_save_f64(&d, &s64), CLUTCH_OK, "save in double");
    expect(clutch_observer_restore_f64(&d, &s64), CLUTCH_OK, "restore in double");
    expect(clutch_observer_update_f64(&d, 1e-3, 2.0, 0.0, NULL), CLUTCH_ERR_NULL, "update_f64(NULL estimate)");
}

static void names(void) {
    int distinct = 1;
    for (int32_t c = -13; c <= 8; c++)
        for (int32_t d = c + 1; d <= 8; d++) distinct &= strcmp(clutch_code_name(c), clutch_code_name(d)) != 0;
    check(distinct && strcmp(clutch_code_name(-14), "unknown") == 0 && strcmp(clutch_code_name(9), "unknown") == 0,
          "every code has its own name, others are \"unknown\"");
    check(strcmp(clutch_code_name(CLUTCH_ERR_EULER_UNSTABLE), "euler_unstable") == 0, "a name");
    const char *v = clutch_version();
    check(v != NULL && strchr(v, '.') != NULL, "the version string");
    printf("library version %s\n", v);
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: %s DATA_DIR\n", argv[0]);
        return 2;
    }
    replays(argv[1]);
    configurations();
    bad_samples();
    save_restore();
    names();
    printf("%d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
