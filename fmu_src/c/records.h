/*
 * records.h - reading and writing the little-endian binary files of the core, bounds-checked: the plan, the
 * model table (resources/model.bin), the builder's request, and serialized FMU states.
 *
 * A container (plan, model table, request) is a 24-byte header, then ``count`` records:
 *
 *     magic[8]  u32 version  u32 count  u64 payload_length     (payload_length: bytes after the header)
 *     record:   u32 tag  u64 length  payload[length]
 *
 * Strings are u32 length + UTF-8 bytes (no NUL inside). Arrays are plain little-endian numbers. Every read
 * goes through a Cursor, which fails (and stays failed) at the first read past its end: a truncated or
 * corrupt file is an error with a reason, never a read out of bounds.
 */
#ifndef ANCF_FMU_RECORDS_H
#define ANCF_FMU_RECORDS_H

#include <stddef.h>
#include <stdint.h>

#define CONTAINER_HEADER 24
#define MAX_STRING (1u << 20) /* longest string accepted in any file, bytes */

typedef struct {
    const uint8_t *p;
    size_t n, off;
    int bad; /* a read failed: every later read fails too */
} Cursor;

Cursor cursor(const void *p, size_t n);
int cur_u8(Cursor *c, uint8_t *v);
int cur_u32(Cursor *c, uint32_t *v);
int cur_u64(Cursor *c, uint64_t *v);
int cur_i64(Cursor *c, int64_t *v);
int cur_f64(Cursor *c, double *v);
/* ``n`` bytes at the cursor (not copied) */
int cur_bytes(Cursor *c, size_t n, const uint8_t **out);
/* a string, malloc'd and NUL-terminated (no NUL inside, at most MAX_STRING bytes) */
int cur_str(Cursor *c, char **out);
/* ``count`` numbers of 8 bytes, malloc'd (count 0: a valid 8-byte block, so the pointer is never NULL) */
int cur_f64s(Cursor *c, uint64_t count, double **out);
int cur_i64s(Cursor *c, uint64_t count, int64_t **out);
int cur_u32s(Cursor *c, uint64_t count, uint32_t **out);
size_t cur_left(const Cursor *c);

typedef struct {
    uint8_t *p;
    size_t n, cap;
    int oom; /* an allocation failed: the buffer is incomplete */
} Buf;

void buf_raw(Buf *b, const void *p, size_t n);
void buf_u8(Buf *b, uint8_t v);
void buf_u32(Buf *b, uint32_t v);
void buf_u64(Buf *b, uint64_t v);
void buf_i64(Buf *b, int64_t v);
void buf_f64(Buf *b, double v);
void buf_str(Buf *b, const char *s);
void buf_free(Buf *b);

/* The records of a container (after its header is checked: magic, a version <= max_version, the length).
 * 0 and ``err`` on failure. */
int container_open(const void *data, size_t n, const char magic[8], uint32_t max_version, uint32_t *version,
                   uint32_t *count, Cursor *records, char *err, size_t n_err);
/* The next record's tag and payload; 0 when the records are corrupt (a length past the end). */
int next_record(Cursor *records, uint32_t *tag, Cursor *payload);
/* Start a container in ``b``; container_end writes the record count and the payload length. */
void container_begin(Buf *b, const char magic[8], uint32_t version);
size_t record_begin(Buf *b, uint32_t tag);
void record_end(Buf *b, size_t at);
void container_end(Buf *b, uint32_t count);

/* the text of errno value ``e`` (strerror_r: no shared buffer; a thread-local one per call site's thread) */
const char *error_text(int e);

/* FNV-1a, 64 bits (the digest of the fixed parameters; fmu_src/runtime/records.py computes the same) */
#define FNV_OFFSET 0xcbf29ce484222325ULL
uint64_t fnv1a(uint64_t h, const void *p, size_t n);
/* CRC-32 (zlib's), the checksum of a plan */
uint32_t crc32_of(const void *p, size_t n);

#endif
