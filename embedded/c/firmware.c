/* The C firmware of issue 25: the C interface's static library, built for
 * thumbv7em-none-eabihf, linked by arm-none-eabi-gcc and run under QEMU (mps2-an386)
 * like the Rust firmware in embedded/firmware: the recorded sequence of embedded/data
 * through the float observer (full and reduced order) and the double one, every estimate
 * compared bit for bit with the host's Rust run, and the instructions of every update
 * counted with SysTick under -icount (the method of embedded/firmware/src/counter.rs).
 * Output lines, parsed by scripts/embedded.sh: FPU, COUNTER, CODES, ICOUNT, BITEXACT or
 * MISMATCH, STACK; the exit status is 0 only if everything matched. Built with
 * -DREPLAY_PAPER for `scripts/embedded.sh --paper` (the data are then the paper's). */
#include <stdint.h>

#include "clutch_observer.h"
#include "replay.h"
#include "startup.h"

_Static_assert(sizeof(clutch_observer_t) == CLUTCH_OBSERVER_SIZE, "observer size");
_Static_assert(_Alignof(clutch_observer_t) == CLUTCH_OBSERVER_ALIGN, "observer alignment");
_Static_assert(sizeof(clutch_state_t) == CLUTCH_STATE_SIZE, "state size");

#ifdef REPLAY_PAPER
#define BASE CLUTCH_BASE_PAPER
#else
#define BASE CLUTCH_BASE_DEFAULT
#endif

extern const uint8_t samples_bin[], samples_bin_end[];
extern const uint8_t expected_full_bin[], expected_full_bin_end[];
extern const uint8_t expected_reduced_bin[], expected_reduced_bin_end[];
extern const uint8_t expected_full_f64_bin[], expected_full_f64_bin_end[];
extern const uint8_t expected_reduced_f64_bin[], expected_reduced_f64_bin_end[];

void replay_write(const char *s) { out_write(s); }

/* SysTick: control and status, reload, current value (a 24-bit down-counter). */
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define MASK 0x00ffffffu
/* Instructions in the calibration block. */
#define CAL_INSNS 1000u

#define BARRIER() __asm__ volatile("" ::: "memory")

/* Ticks for CAL_INSNS instructions. */
static uint32_t per_cal;

__attribute__((noinline)) static void nops_0(void) { BARRIER(); }
__attribute__((noinline)) static void nops_1000(void) { __asm__ volatile(".rept 1000\n nop\n .endr"); }
__attribute__((noinline)) static void nops_2000(void) { __asm__ volatile(".rept 2000\n nop\n .endr"); }

/* Ticks of a call, with the same code around every call. */
__attribute__((noinline)) static uint32_t ticks_of(void (*f)(void)) {
    BARRIER();
    uint32_t t0 = SYST_CVR;
    BARRIER();
    f();
    BARRIER();
    uint32_t t1 = SYST_CVR;
    BARRIER();
    return (t0 - t1) & MASK;
}

/* Start SysTick on the core clock and calibrate on blocks of 1000 and 2000 nops (twice:
 * the first pass runs freshly translated code, counter.rs says why). 0 if the ticks are
 * not proportional to the instructions (not run under -icount). */
static int counter_start(void) {
    SYST_RVR = MASK;
    SYST_CVR = 0u;
    SYST_CSR = 0x5u; /* enable, core clock, no interrupt */
    uint32_t t0 = 0, t1 = 0, t2 = 0;
    for (int i = 0; i < 2; i++) {
        t0 = ticks_of(nops_0);
        t1 = ticks_of(nops_1000);
        t2 = ticks_of(nops_2000);
    }
    uint32_t one = t1 - t0, two = t2 - t0;
    replay_put("COUNTER ");
    replay_put_u32(one);
    replay_put(" SysTick ticks per 1000 instructions");
    replay_line();
    if (one < CAL_INSNS || (two > 2u * one ? two - 2u * one : 2u * one - two) > 2u) {
        replay_put("ERROR instruction counter: not linear (run under qemu -icount)");
        replay_line();
        return 0;
    }
    per_cal = one;
    return 1;
}

static uint32_t insns(uint32_t ticks) {
    return (uint32_t)(((uint64_t)ticks * CAL_INSNS + per_cal / 2u) / per_cal);
}

/* One counted update: the SysTick reads around the call, as the Rust firmware's
 * counted_update does around observer_update_f32. */
__attribute__((noinline)) uint32_t replay_update_f32(clutch_observer_t *obs, const float s[3],
                                                     clutch_estimate_t *est, clutch_code_t *code) {
    float y = s[0], supp = s[1], ex = s[2];
    BARRIER();
    uint32_t t0 = SYST_CVR;
    BARRIER();
    clutch_code_t c = clutch_observer_update(obs, y, supp, ex, est);
    BARRIER();
    uint32_t t1 = SYST_CVR;
    BARRIER();
    *code = c;
    return insns((t0 - t1) & MASK);
}

__attribute__((noinline)) uint32_t replay_update_f64(clutch_observer_f64_t *obs, const double s[3],
                                                     clutch_estimate_f64_t *est, clutch_code_t *code) {
    double y = s[0], supp = s[1], ex = s[2];
    BARRIER();
    uint32_t t0 = SYST_CVR;
    BARRIER();
    clutch_code_t c = clutch_observer_update_f64(obs, y, supp, ex, est);
    BARRIER();
    uint32_t t1 = SYST_CVR;
    BARRIER();
    *code = c;
    return insns((t0 - t1) & MASK);
}

/* The IEEE mode the host runs in: FZ = 0, DN = 0, round to nearest (FPSCR bits 24, 25,
 * 22-23), and the FPU enabled (CPACR CP10, CP11). */
static int fpu_is_ieee(void) {
    uint32_t cpacr = *(volatile uint32_t *)0xE000ED88u;
    uint32_t fpscr;
    __asm__ volatile("vmrs %0, fpscr" : "=r"(fpscr));
    replay_put("FPU CPACR=");
    replay_put_hex(cpacr);
    replay_put(" FPSCR=");
    replay_put_hex(fpscr);
    replay_line();
    if ((cpacr >> 20 & 0xfu) != 0xfu || (fpscr & (3u << 24 | 3u << 22)) != 0u) {
        replay_put("ERROR the FPU is not enabled in IEEE mode: results cannot match the host");
        replay_line();
        return 0;
    }
    return 1;
}

/* Stack use: paint the free stack below the caller's frame, run, and find the deepest
 * word that changed. */
#define PAINT 0x5aa5c33cu
extern uint32_t _ebss;

static uint32_t *stack_paint(void) {
    uint32_t *sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    uint32_t *top = sp - 64; /* leave this function's own frame alone */
    for (uint32_t *p = &_ebss; p < top; p++) *p = PAINT;
    return top;
}

static uint32_t stack_used(const uint32_t *top) {
    const uint32_t *p = &_ebss;
    while (p < top && *p == PAINT) p++;
    return (uint32_t)((const uint8_t *)top - (const uint8_t *)p);
}

/* The deepest stack of a call of the library from `f`, bytes (rounded up to a word). */
static uint32_t deepest(int (*f)(void), int *ok) {
    const uint32_t *top = stack_paint();
    *ok &= f();
    return stack_used(top);
}

static clutch_observer_t probe;
static clutch_estimate_t probe_est;

static int probe_init(void) {
    clutch_config_t cfg;
    return clutch_config_default(&cfg) == CLUTCH_OK && clutch_observer_init(&probe, &cfg, 1e-3f, 0.0f, 0.0f) == CLUTCH_OK;
}

static int probe_update(void) { return clutch_observer_update(&probe, 1.1e-3f, 0.5f, 0.0f, &probe_est) >= 0; }

/* The calls the replay does not make, on the target too: check, version, and a save and
 * restore in the middle of a run, after which the updates must repeat bit for bit. */
static int rest_of_the_interface(void) {
    static clutch_state_t saved;
    clutch_config_t cfg;
    clutch_estimate_t first[50], again;
    int ok = clutch_config_default(&cfg) == CLUTCH_OK && clutch_config_check(&cfg) == CLUTCH_OK;
    cfg.substeps = 0;
    ok &= clutch_config_check(&cfg) == CLUTCH_ERR_OUT_OF_RANGE;
    ok &= clutch_version() != 0 && clutch_version()[0] != '\0';
    ok &= probe_init() && clutch_observer_save(&probe, &saved) == CLUTCH_OK;
    for (int k = 0; k < 50; k++) clutch_observer_update(&probe, 1e-3f + 1e-5f * (float)k, 0.5f, 0.0f, &first[k]);
    ok &= clutch_observer_restore(&probe, &saved) == CLUTCH_OK;
    for (int k = 0; k < 50; k++) {
        uint64_t a[REPLAY_WORDS], b[REPLAY_WORDS];
        clutch_observer_update(&probe, 1e-3f + 1e-5f * (float)k, 0.5f, 0.0f, &again);
        replay_words_f32(&again, a);
        replay_words_f32(&first[k], b);
        for (int i = 0; i < REPLAY_WORDS; i++) ok &= a[i] == b[i];
    }
    static clutch_observer_f64_t d;
    static clutch_state_f64_t s64;
    clutch_config_f64_t c64;
    clutch_estimate_f64_t e64;
    ok &= clutch_config_paper_f64(&c64) == CLUTCH_OK && clutch_config_check_f64(&c64) == CLUTCH_OK;
    ok &= clutch_observer_init_f64(&d, &c64, 1e-3, 0.0, 0.0) == CLUTCH_OK;
    ok &= clutch_observer_save_f64(&d, &s64) == CLUTCH_OK && clutch_observer_restore_f64(&d, &s64) == CLUTCH_OK;
    ok &= clutch_observer_update_f64(&d, 1e-3, 0.5, 0.0, &e64) == CLUTCH_OK;
    replay_put(ok ? "API check, version, save and restore: ok" : "ERROR check, version, save or restore");
    replay_line();
    return ok;
}

#define RUN(name, order, file) \
    {name, BASE, order, samples_bin, (size_t)(samples_bin_end - samples_bin), file, (size_t)(file##_end - file)}

int main(void) {
    if (!fpu_is_ieee() || !counter_start()) return 1;
    const replay_run runs[] = {RUN("c-full", CLUTCH_ORDER_FULL, expected_full_bin),
                               RUN("c-reduced", CLUTCH_ORDER_REDUCED, expected_reduced_bin),
                               RUN("c-full-f64", CLUTCH_ORDER_FULL, expected_full_f64_bin),
                               RUN("c-reduced-f64", CLUTCH_ORDER_REDUCED, expected_reduced_f64_bin)};
    int ok = 1;
    ok &= replay_f32(&runs[0]);
    ok &= replay_f32(&runs[1]);
    ok &= replay_f64(&runs[2]);
    ok &= replay_f64(&runs[3]);
    ok &= rest_of_the_interface();
    uint32_t init = deepest(probe_init, &ok);
    uint32_t update = deepest(probe_update, &ok);
    replay_put("STACK init=");
    replay_put_u32(init);
    replay_put(" update=");
    replay_put_u32(update);
    replay_put(" bytes (float observer, the deepest of one call)");
    replay_line();
    return ok ? 0 : 1;
}
