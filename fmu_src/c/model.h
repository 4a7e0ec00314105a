/*
 * model.h - what the core knows of one FMU: its variables (with their start values), its log categories,
 * its native family and where its builder is, read at instantiation from resources/model.bin (written by
 * the build from the slave's declarations, fmu_src/packaging/model_table.py). Immutable once loaded.
 *
 * model.bin is a container (records.h), magic "ANCFMODL", version 1, records:
 *   1 NAME str | 2 GUID str | 3 FAMILY str ("mechanism", "controller")
 *   4 BUILDER str runtime module, str slave module, str slave class
 *   5 VARIABLE u32 vr, u8 type, u8 causality, str name, start value (f64 | i64 | str by type)
 *   6 CATEGORY str (a log category, in modelDescription.xml's order)
 *   7 REQUIRES str (what the builder needs, for messages: "python3 >= 3.9 with numpy, ...")
 * Value references are 0..n-1, in the order of the records.
 */
#ifndef ANCF_FMU_MODEL_H
#define ANCF_FMU_MODEL_H

#include <stddef.h>
#include <stdint.h>

#define MODEL_FILE "model.bin"
#define PLAN_FILE "plan.bin"

/* FMI 3.0 only: T_UINT64 (a structural parameter, C_STRUCTURAL), T_REAL_ARRAY (its start value in model.bin
 * is the u32 value reference of the structural parameter that is its size) */
enum { T_REAL = 1, T_INTEGER = 2, T_BOOLEAN = 3, T_STRING = 4, T_UINT64 = 5, T_REAL_ARRAY = 6 };
enum { C_PARAMETER = 1, C_CALCULATED = 2, C_INPUT = 3, C_OUTPUT = 4, C_STRUCTURAL = 5 };

typedef struct {
    double r;  /* T_REAL */
    int64_t i; /* T_INTEGER, T_BOOLEAN, T_UINT64; T_REAL_ARRAY: the number of elements */
    char *s;   /* T_STRING (owned, never NULL once set) */
    double *a; /* T_REAL_ARRAY: the elements (owned; NULL in a start value: zeros) */
} Value;

typedef struct {
    char *name;
    uint8_t type, causality;
    Value start;
    uint32_t dim; /* T_REAL_ARRAY: the value reference of its size */
} Variable;

typedef struct {
    char *name, *guid, *family;
    char *runtime_module, *slave_module, *slave_class, *requires;
    Variable *vars;
    uint32_t n_vars;
    char **categories;
    uint32_t n_categories;
    uint32_t *inputs; /* the value references of the Real inputs, in declaration order */
    uint32_t n_inputs;
} Model;

int model_load(const char *resources, Model *m, char *err, size_t n_err);
void model_free(Model *m);

/* a whole file into memory (0 and ``err`` on failure; ``missing`` set when it does not exist) */
int read_file(const char *path, uint8_t **data, size_t *n, int *missing, char *err, size_t n_err);
char *path_join(const char *dir, const char *name);

/* values: copy (strings duplicated; 0 when out of memory), free, read by type from a cursor */
int value_copy(Value *dst, const Value *src, int type);
void value_free(Value *v, int type);
const char *type_name(int type);
const char *causality_name(int causality);

/* the digest of the parameters' values (causality parameter), in value-reference order:
 * FNV-1a over u32 vr, u8 type, then the value (f64 bits | i64 | u32 length + bytes) */
uint64_t params_digest(const Model *m, const Value *values);
/* index of Real input ``vr`` among m->inputs, or -1 */
int input_index(const Model *m, uint32_t vr);

#endif
