/* The firmware's runtime (startup.c). */
#ifndef CLUTCH_STARTUP_H
#define CLUTCH_STARTUP_H

/* Write a NUL-terminated string to the semihosting console (sent at each newline). */
void out_write(const char *s);
/* End the QEMU run: exit status 0 if `ok`, 1 otherwise. */
void out_exit(int ok) __attribute__((noreturn));

#endif
