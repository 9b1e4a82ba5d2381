/* The body of replay_f32 and replay_f64 (included twice by replay.c, with REAL, SUFFIX,
 * OBSERVER, ESTIMATE, CONFIG, CONFIG_DEFAULT, CONFIG_PAPER, INIT, GET_ESTIMATE and WIDTH
 * defined). */

/* The words of an estimate, as the record stores them. */
void SUFFIX(replay_words)(const ESTIMATE *e, uint64_t out[REPLAY_WORDS]) {
    const REAL scalars[REPLAY_WORDS - 1] = {e->y_hat,        e->v_hat,        e->z_hat,   e->m_hat_a, e->m_hat_b,
                                            e->p_hat_a,      e->p_hat_b,      e->theta_hat[0],
                                            e->theta_hat[1], e->d_hat,        e->f_hat,   e->c_scale[0],
                                            e->c_scale[1]};
    for (int i = 0; i < REPLAY_WORDS - 1; i++) {
#if WIDTH == 4
        uint32_t w;
#else
        uint64_t w;
#endif
        memcpy(&w, &scalars[i], sizeof w);
        out[i] = w;
    }
    out[REPLAY_WORDS - 1] = STATUS_WORD(e);
}

/* Compare estimate k with record k; print the fields that differ. */
static int SUFFIX(same)(const replay_run *run, uint32_t k, const ESTIMATE *e) {
    const size_t record = (size_t)REPLAY_WORDS * WIDTH;
    if ((size_t)(k + 1u) * record > run->expected_len) {
        replay_put("MISMATCH ");
        replay_put(run->name);
        replay_put(" sample ");
        replay_put_u32(k);
        replay_put(": the host has no estimate for it");
        replay_line();
        return 0;
    }
    uint64_t got[REPLAY_WORDS];
    SUFFIX(replay_words)(e, got);
    int ok = 1;
    for (int i = 0; i < REPLAY_WORDS; i++) {
        uint64_t want = word(run->expected + (size_t)k * record + (size_t)i * WIDTH, WIDTH);
        if (got[i] != want) {
            replay_put("MISMATCH ");
            replay_put(run->name);
            replay_put(" sample ");
            replay_put_u32(k);
            replay_put(" ");
            replay_put(FIELD_NAMES[i]);
            replay_put(": C ");
            replay_put_hex(got[i]);
            replay_put(" host ");
            replay_put_hex(want);
            replay_line();
            ok = 0;
        }
    }
    return ok;
}

int SUFFIX(replay)(const replay_run *run) {
    static OBSERVER obs; /* static: the observer in a C program's .bss, as on an ECU */
    const size_t n = run->samples_len / REPLAY_SAMPLE_BYTES;
    if (n == 0u) {
        replay_put("ERROR no samples");
        replay_line();
        return 0;
    }
    REAL s[3];
    for (int j = 0; j < 3; j++) s[j] = (REAL)f32_of(run->samples + 4 * j);
    CONFIG config;
    clutch_code_t code = run->base == CLUTCH_BASE_PAPER ? CONFIG_PAPER(&config) : CONFIG_DEFAULT(&config);
    config.order = run->order;
    if (code == CLUTCH_OK) code = INIT(&obs, &config, s[0], s[1], s[2]);
    if (code != CLUTCH_OK) {
        replay_put("ERROR ");
        replay_put(run->name);
        replay_put(" init: ");
        replay_put(clutch_code_name(code));
        replay_line();
        return 0;
    }
    ESTIMATE est;
    if (GET_ESTIMATE(&obs, &est) != CLUTCH_OK || !SUFFIX(same)(run, 0, &est)) return 0;

    uint32_t seen[CODES] = {0};
    uint64_t total = 0;
    uint32_t max = 0, min = UINT32_MAX;
    for (uint32_t k = 1; k < n; k++) {
        for (int j = 0; j < 3; j++) s[j] = (REAL)f32_of(run->samples + (size_t)k * REPLAY_SAMPLE_BYTES + 4 * j);
        uint32_t insns = SUFFIX(replay_update)(&obs, s, &est, &code);
        total += insns;
        max = insns > max ? insns : max;
        min = insns < min ? insns : min;
        if (!SUFFIX(same)(run, k, &est)) return 0;
        /* A status code, never an error; CLUTCH_OK exactly when the status says nothing. */
        if (code < 0 || code >= CODES || (code == CLUTCH_OK) != ((STATUS_WORD(&est) & 0xfeu) == 0u)) {
            replay_put("MISMATCH ");
            replay_put(run->name);
            replay_put(" sample ");
            replay_put_u32(k);
            replay_put(": code ");
            replay_put(clutch_code_name(code));
            replay_put(" does not fit status ");
            replay_put_hex(STATUS_WORD(&est));
            replay_line();
            return 0;
        }
        seen[code]++;
    }
    if (n * (size_t)REPLAY_WORDS * WIDTH != run->expected_len) {
        replay_put("MISMATCH ");
        replay_put(run->name);
        replay_put(" the host has another number of estimates than the ");
        replay_put_u32((uint32_t)n);
        replay_put(" samples");
        replay_line();
        return 0;
    }
    put_codes(run->name, seen);
    if (total > 0u) {
        const uint32_t updates = (uint32_t)(n - 1u);
        replay_put("ICOUNT ");
        replay_put(run->name);
        replay_put(" updates=");
        replay_put_u32(updates);
        replay_put(" total=");
        replay_put_u32((uint32_t)total);
        replay_put(" mean=");
        replay_put_u32((uint32_t)(total / updates));
        replay_put(" max=");
        replay_put_u32(max);
        replay_put(" min=");
        replay_put_u32(min);
        replay_line();
    }
    replay_put("BITEXACT ");
    replay_put(run->name);
    replay_put(" ");
    replay_put_u32((uint32_t)n);
    replay_put(" estimates");
    replay_line();
    return 1;
}
