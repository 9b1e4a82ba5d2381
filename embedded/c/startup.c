/* The bare-metal runtime of the C firmware: the vector table, the reset handler (FPU on,
 * .data copied, .bss zeroed, main, exit), semihosting output and exit, the fault
 * handler. */
#include <stdint.h>

#include "startup.h"

extern uint32_t _data, _edata, _data_load, _bss, _ebss, _stack_top;
int main(void);

/* Semihosting: `bkpt 0xab` with the operation in r0 and its argument in r1. */
static uint32_t semihost(uint32_t op, const void *arg) {
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

#define SYS_OPEN 0x01u
#define SYS_WRITE 0x05u
#define SYS_EXIT 0x18u
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u
#define ADP_STOPPED_RUN_TIME_ERROR 0x20023u

/* Output goes to the host's standard output (":tt" opened for writing, as the Rust
 * firmware's semihosting crate does), a line at a time. */
static char line[256];
static uint32_t used;
static uint32_t stdout_handle = UINT32_MAX;

static void flush(void) {
    if (stdout_handle == UINT32_MAX) {
        const uint32_t open[3] = {(uint32_t)(uintptr_t)":tt", 4u /* "w" */, 3u};
        stdout_handle = semihost(SYS_OPEN, open);
    }
    const uint32_t write[3] = {stdout_handle, (uint32_t)(uintptr_t)line, used};
    semihost(SYS_WRITE, write);
    used = 0;
}

void out_write(const char *s) {
    for (; *s != '\0'; s++) {
        line[used++] = *s;
        if (*s == '\n' || used == sizeof line) flush();
    }
}

void out_exit(int ok) {
    if (used != 0u) flush();
    semihost(SYS_EXIT, (const void *)(uintptr_t)(ok ? ADP_STOPPED_APPLICATION_EXIT : ADP_STOPPED_RUN_TIME_ERROR));
    for (;;) {
    }
}

static void fault(void) {
    out_write("ERROR hard fault or unexpected exception\n");
    out_exit(0);
}

void reset(void) {
    /* CPACR: full access to CP10 and CP11 (the FPU) before any floating-point code. */
    volatile uint32_t *cpacr = (volatile uint32_t *)0xE000ED88u;
    *cpacr |= 0xFu << 20;
    __asm__ volatile("dsb\n isb" ::: "memory");
    for (uint32_t *src = &_data_load, *dst = &_data; dst < &_edata;) *dst++ = *src++;
    for (uint32_t *dst = &_bss; dst < &_ebss;) *dst++ = 0u;
    out_exit(main() == 0);
}

/* Initial stack pointer, reset, and the fourteen system exceptions (all faults). */
__attribute__((section(".vectors"), used)) static void (*const vectors[16])(void) = {
    (void (*)(void))&_stack_top, reset, fault, fault, fault, fault, fault, fault,
    fault,                       fault, fault, fault, fault, fault, fault, fault};
