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

#define SYS_WRITE0 0x04u
#define SYS_EXIT 0x18u
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u
#define ADP_STOPPED_RUN_TIME_ERROR 0x20023u

/* Output goes out a line at a time (one semihosting call each). */
static char line[256];
static uint32_t used;

void out_write(const char *s) {
    for (; *s != '\0'; s++) {
        line[used++] = *s;
        if (*s == '\n' || used == sizeof line - 1u) {
            line[used] = '\0';
            semihost(SYS_WRITE0, line);
            used = 0;
        }
    }
}

void out_exit(int ok) {
    if (used != 0u) out_write("\n");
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
