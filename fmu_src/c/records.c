/*
 * records.c - bounds-checked little-endian reading (Cursor), growing buffers (Buf), the record container
 * and the FNV-1a digest. The machine is little-endian (x86-64); numbers are copied with memcpy, so the
 * input needs no alignment.
 */
#define _GNU_SOURCE
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "records.h"

const char *error_text(int e) {
    static __thread char buf[128];
    return strerror_r(e, buf, sizeof buf); /* GNU: the message, in buf or a static string */
}

Cursor cursor(const void *p, size_t n) {
    Cursor c = {(const uint8_t *)p, n, 0, 0};
    return c;
}

size_t cur_left(const Cursor *c) { return c->bad ? 0 : c->n - c->off; }

int cur_bytes(Cursor *c, size_t n, const uint8_t **out) {
    if (c->bad || n > c->n - c->off) {
        c->bad = 1;
        return 0;
    }
    *out = c->p + c->off;
    c->off += n;
    return 1;
}

#define CUR_NUMBER(fn, T)                        \
    int fn(Cursor *c, T *v) {                    \
        const uint8_t *p;                        \
        if (!cur_bytes(c, sizeof(T), &p)) return 0; \
        memcpy(v, p, sizeof(T));                 \
        return 1;                                \
    }

CUR_NUMBER(cur_u8, uint8_t)
CUR_NUMBER(cur_u32, uint32_t)
CUR_NUMBER(cur_u64, uint64_t)
CUR_NUMBER(cur_i64, int64_t)
CUR_NUMBER(cur_f64, double)

int cur_str(Cursor *c, char **out) {
    uint32_t n;
    const uint8_t *p;
    if (!cur_u32(c, &n) || n > MAX_STRING || !cur_bytes(c, n, &p) || memchr(p, 0, n)) {
        c->bad = 1;
        return 0;
    }
    char *s = malloc((size_t)n + 1);
    if (!s) {
        c->bad = 1;
        return 0;
    }
    memcpy(s, p, n);
    s[n] = '\0';
    *out = s;
    return 1;
}

static int cur_block(Cursor *c, uint64_t count, size_t size, void **out) {
    const uint8_t *p;
    if (c->bad || count > (c->n - c->off) / size || !cur_bytes(c, (size_t)count * size, &p)) {
        c->bad = 1;
        return 0;
    }
    void *a = malloc(count ? (size_t)count * size : 8);
    if (!a) {
        c->bad = 1;
        return 0;
    }
    memcpy(a, p, (size_t)count * size);
    *out = a;
    return 1;
}

int cur_f64s(Cursor *c, uint64_t count, double **out) { return cur_block(c, count, 8, (void **)out); }
int cur_i64s(Cursor *c, uint64_t count, int64_t **out) { return cur_block(c, count, 8, (void **)out); }
int cur_u32s(Cursor *c, uint64_t count, uint32_t **out) { return cur_block(c, count, 4, (void **)out); }

/* ------------------------------------------------------------------ buffers */
void buf_raw(Buf *b, const void *p, size_t n) {
    if (b->oom) return;
    if (b->n + n > b->cap) {
        size_t cap = b->cap ? b->cap : 256;
        while (cap < b->n + n) cap *= 2;
        uint8_t *q = realloc(b->p, cap);
        if (!q) {
            b->oom = 1;
            return;
        }
        b->p = q;
        b->cap = cap;
    }
    memcpy(b->p + b->n, p, n);
    b->n += n;
}

void buf_u8(Buf *b, uint8_t v) { buf_raw(b, &v, 1); }
void buf_u32(Buf *b, uint32_t v) { buf_raw(b, &v, 4); }
void buf_u64(Buf *b, uint64_t v) { buf_raw(b, &v, 8); }
void buf_i64(Buf *b, int64_t v) { buf_raw(b, &v, 8); }
void buf_f64(Buf *b, double v) { buf_raw(b, &v, 8); }

void buf_str(Buf *b, const char *s) {
    size_t n = strlen(s);
    buf_u32(b, (uint32_t)n);
    buf_raw(b, s, n);
}

void buf_free(Buf *b) {
    free(b->p);
    memset(b, 0, sizeof *b);
}

/* ------------------------------------------------------------------ the container */
int container_open(const void *data, size_t n, const char magic[8], uint32_t max_version, uint32_t *version,
                   uint32_t *count, Cursor *records, char *err, size_t n_err) {
    Cursor c = cursor(data, n);
    const uint8_t *m;
    uint64_t length;
    if (!cur_bytes(&c, 8, &m) || memcmp(m, magic, 8) != 0) {
        snprintf(err, n_err, "not a %.8s file (%zu bytes, no %.8s header)", magic, n, magic);
        return 0;
    }
    cur_u32(&c, version);
    cur_u32(&c, count);
    if (!cur_u64(&c, &length)) {
        snprintf(err, n_err, "%.8s header truncated (%zu bytes)", magic, n);
        return 0;
    }
    if (*version == 0 || *version > max_version) {
        snprintf(err, n_err, "%.8s format version %u; this FMU reads versions 1..%u", magic, *version, max_version);
        return 0;
    }
    if (length != n - CONTAINER_HEADER) {
        snprintf(err, n_err, "%.8s file of %zu bytes, its header says %llu (truncated or corrupt)", magic, n,
                 (unsigned long long)(length + CONTAINER_HEADER));
        return 0;
    }
    *records = cursor((const uint8_t *)data + CONTAINER_HEADER, (size_t)length);
    return 1;
}

int next_record(Cursor *records, uint32_t *tag, Cursor *payload) {
    uint64_t length;
    const uint8_t *p;
    if (!cur_u32(records, tag) || !cur_u64(records, &length) || length > cur_left(records) ||
        !cur_bytes(records, (size_t)length, &p))
        return 0;
    *payload = cursor(p, (size_t)length);
    return 1;
}

void container_begin(Buf *b, const char magic[8], uint32_t version) {
    buf_raw(b, magic, 8);
    buf_u32(b, version);
    buf_u32(b, 0);
    buf_u64(b, 0);
}

size_t record_begin(Buf *b, uint32_t tag) {
    buf_u32(b, tag);
    buf_u64(b, 0);
    return b->n;
}

void record_end(Buf *b, size_t at) {
    if (b->oom) return;
    uint64_t length = b->n - at;
    memcpy(b->p + at - 8, &length, 8);
}

void container_end(Buf *b, uint32_t count) {
    if (b->oom) return;
    uint64_t length = b->n - CONTAINER_HEADER;
    memcpy(b->p + 12, &count, 4);
    memcpy(b->p + 16, &length, 8);
}

uint64_t fnv1a(uint64_t h, const void *p, size_t n) {
    const uint8_t *q = p;
    for (size_t i = 0; i < n; i++) {
        h ^= q[i];
        h *= 0x100000001b3ULL;
    }
    return h;
}

uint32_t crc32_of(const void *p, size_t n) {
    uint32_t table[256];
    for (uint32_t i = 0; i < 256; i++) {
        uint32_t c = i;
        for (int k = 0; k < 8; k++) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        table[i] = c;
    }
    const uint8_t *q = p;
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) crc = table[(crc ^ q[i]) & 0xFF] ^ (crc >> 8);
    return crc ^ 0xFFFFFFFFu;
}
