/* The recorded sequence and the host's estimates (embedded/data, found through the
 * assembler's include path), in flash as read-only data. */
    .section .rodata.replay, "a"
    .macro blob name, file
    .balign 8
    .global \name, \name\()_end
\name:
    .incbin "\file"
\name\()_end:
    .endm
    blob samples_bin, "samples.bin"
    blob expected_full_bin, "expected-full.bin"
    blob expected_reduced_bin, "expected-reduced.bin"
    blob expected_full_f64_bin, "expected-full-f64.bin"
    blob expected_reduced_f64_bin, "expected-reduced-f64.bin"
