/* The recorded sequence of embedded/data through the C interface, every estimate compared
 * bit for bit with the host's Rust run (the formats of embedded/record/src/lib.rs). Shared
 * by the host test (host.c) and the Cortex-M4F firmware (firmware.c); each provides the
 * three functions at the end. */
#ifndef CLUTCH_REPLAY_H
#define CLUTCH_REPLAY_H

#include <stddef.h>
#include <stdint.h>

#include "clutch_observer.h"

/* Bytes per sample in samples.bin: position, supply duty, exhaust duty, each a
 * little-endian float. */
#define REPLAY_SAMPLE_BYTES 12
/* Words per estimate record: the 13 scalar fields, then the status word. */
#define REPLAY_WORDS 14

/* One run: a name for the output lines, the configuration's base and order, the samples
 * and the host's estimates (expected-*.bin, 4 bytes per word for float, 8 for double). */
typedef struct {
    const char *name;
    uint32_t base;
    uint32_t order;
    const uint8_t *samples;
    size_t samples_len;
    const uint8_t *expected;
    size_t expected_len;
} replay_run;

/* Run the sequence through the float (double) observer; 1 if every estimate matched
 * and every code was consistent with it. Prints `NEW`, `CODES`, `ICOUNT` (when the
 * platform counts) and `BITEXACT <name> <n> estimates` or `MISMATCH ...` lines. */
int replay_f32(const replay_run *run);
int replay_f64(const replay_run *run);

/* The words of an estimate as a record stores them: the bit patterns of the 13 scalar
 * fields, then the status word (padding bytes of the struct are not part of it). */
void replay_words_f32(const clutch_estimate_t *e, uint64_t out[REPLAY_WORDS]);
void replay_words_f64(const clutch_estimate_f64_t *e, uint64_t out[REPLAY_WORDS]);

/* Output helpers for the platforms. */
void replay_put(const char *s);
void replay_put_u32(uint32_t x);
void replay_put_hex(uint64_t x);
void replay_line(void);

/* Provided by the platform: write a NUL-terminated string (buffered up to a newline is
 * fine); one update, returning the instructions it took (0 if the platform does not
 * count); the same for init. */
void replay_write(const char *s);
uint32_t replay_update_f32(clutch_observer_t *obs, const float sample[3], clutch_estimate_t *est,
                           clutch_code_t *code);
uint32_t replay_update_f64(clutch_observer_f64_t *obs, const double sample[3], clutch_estimate_f64_t *est,
                           clutch_code_t *code);

#endif
