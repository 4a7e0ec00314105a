/*
 * builder.c - the builder process: a separate Python (never the host's interpreter) that turns parameter
 * values into a plan, run when no plan fits (the parameters differ from the start values of the prebuilt
 * one).
 *
 * A self-contained FMU carries its builder, frozen (resources/builder/ancf_builder/ancf_builder, from
 * fmu_src/packaging/freeze.py): when it is there, it is used, made executable first if the host's unzip lost
 * the mode bits, and it runs
 *     ancf_builder <resources> <runtime builder module> <slave module> <slave class> <host pid>
 * Otherwise (the light flavour) the Python: ANCF_FMU_PYTHON (a python executable) if set, else the first
 * python3 on PATH. It runs
 *     python -I -B -c BOOTSTRAP <resources> <runtime builder module> <slave module> <slave class> <host pid>
 * with NUMBA_DISABLE_JIT=1 added to the environment (the builder never runs a compiled kernel: the native
 * init computes the state), stdin and stdout on pipes (O_CLOEXEC: no other process inherits them), stderr
 * on /dev/null, started with posix_spawn (no shell). The core writes the request (a container "ANCFRQST":
 * the parameter values by name and type, the start time, the tolerance, the instance name, the logging
 * flag), reads the plan from stdout, closes stdin and waits for the process. A process that does not answer
 * within ANCF_FMU_BUILDER_TIMEOUT seconds (default BUILDER_TIMEOUT) is killed. The child dies with the host:
 * it sets PR_SET_PDEATHSIG itself and exits when its stdin reaches EOF; it writes no file.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "instance.h"
#include "records.h"

extern char **environ;

#define ENV_PYTHON "ANCF_FMU_PYTHON"
#define ENV_TIMEOUT "ANCF_FMU_BUILDER_TIMEOUT"
#define BUILDER_TIMEOUT 120.0 /* seconds */
#define MAX_PLAN ((uint64_t)1 << 34)
#define BUNDLED_BUILDER "builder/ancf_builder/ancf_builder" /* in resources/ (fmu_src/packaging/freeze.py) */
static const char BOOTSTRAP[] =
    "import sys, importlib\nsys.path.insert(0, sys.argv[1])\nimportlib.import_module(sys.argv[2]).main(sys.argv[1:])\n";

typedef struct {
    pid_t pid;
    int to_child, from_child; /* our ends of the pipes, non-blocking */
    double deadline;
    int bundled; /* python is the FMU's frozen builder */
    char python[4096], tried[4400];
} Child;

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static double timeout_seconds(void) {
    const char *s = getenv(ENV_TIMEOUT);
    char *end;
    double t = s ? strtod(s, &end) : 0.0;
    return (s && end != s && isfinite(t) && t > 0) ? t : BUILDER_TIMEOUT;
}

/* ------------------------------------------------------------------ which Python */
/* the FMU's own frozen builder, if it has one (1: use it; 0: none, or it cannot be made executable) */
static int find_bundled(Child *ch, const char *resources) {
    int n = snprintf(ch->python, sizeof ch->python, "%s/%s", resources, BUNDLED_BUILDER);
    struct stat st;
    if (n <= 0 || (size_t)n >= sizeof ch->python || stat(ch->python, &st) != 0 || !S_ISREG(st.st_mode)) return 0;
    if (access(ch->python, X_OK) != 0) /* an unzip that dropped the mode bits (Python's zipfile does) */
        chmod(ch->python, st.st_mode | S_IXUSR | S_IRUSR);
    if (access(ch->python, X_OK) != 0) return 0;
    snprintf(ch->tried, sizeof ch->tried, "the FMU's bundled builder %s", ch->python);
    return ch->bundled = 1;
}

static int find_python(Child *ch, const char *requires, char *err, size_t n_err) {
    const char *env = getenv(ENV_PYTHON);
    if (env && *env) {
        snprintf(ch->tried, sizeof ch->tried, "%s=%s", ENV_PYTHON, env);
        if (access(env, X_OK) == 0) return snprintf(ch->python, sizeof ch->python, "%s", env), 1;
        snprintf(err, n_err, "%s: not an executable file. It must name a python executable (%s)", ch->tried,
                 requires);
        return 0;
    }
    const char *path = getenv("PATH");
    for (const char *p = path ? path : ""; *p;) {
        size_t n = strcspn(p, ":");
        if (n > 0 && n < 4000) {
            snprintf(ch->python, sizeof ch->python, "%.*s/python3", (int)n, p);
            if (access(ch->python, X_OK) == 0) {
                snprintf(ch->tried, sizeof ch->tried, "%s not set; python3 on PATH: %s", ENV_PYTHON, ch->python);
                return 1;
            }
        }
        p += n + (p[n] == ':');
    }
    snprintf(err, n_err, "%s not set and no python3 on PATH: these parameters need a Python process to build the "
             "model (%s); set %s to one", ENV_PYTHON, requires, ENV_PYTHON);
    return 0;
}

/* ------------------------------------------------------------------ the request */
static void write_value(Buf *b, int type, const Value *v) {
    if (type == T_REAL) buf_f64(b, v->r);
    else if (type == T_STRING) buf_str(b, v->s);
    else buf_i64(b, v->i);
}

static int request(const Instance *c, Buf *b) {
    uint32_t count = 0;
    size_t at;
    container_begin(b, "ANCFRQST", 1);
    for (uint32_t vr = 0; vr < c->model.n_vars; vr++) {
        const Variable *v = &c->model.vars[vr];
        if (v->causality != C_PARAMETER && v->causality != C_STRUCTURAL) continue;
        at = record_begin(b, 1);
        buf_u32(b, vr);
        buf_u8(b, v->type);
        buf_str(b, v->name);
        write_value(b, v->type, &c->values[vr]);
        record_end(b, at), count++;
    }
    at = record_begin(b, 2), buf_f64(b, c->run.t0), record_end(b, at), count++;
    at = record_begin(b, 3), buf_u8(b, (uint8_t)c->run.tol_defined), buf_f64(b, c->run.tolerance), record_end(b, at), count++;
    at = record_begin(b, 4), buf_str(b, c->name), record_end(b, at), count++;
    at = record_begin(b, 5), buf_u8(b, (uint8_t)c->logging_on), record_end(b, at), count++;
    container_end(b, count);
    return !b->oom;
}

/* ------------------------------------------------------------------ the process */
static int high_fd(int fd) { /* our pipe ends never take 0, 1 or 2 (a host that closed its stdin) */
    if (fd > 2) return fd;
    int moved = fcntl(fd, F_DUPFD_CLOEXEC, 3);
    close(fd);
    return moved;
}

static int make_pipe(int fds[2]) {
    if (pipe2(fds, O_CLOEXEC) != 0) return 0;
    fds[0] = high_fd(fds[0]);
    fds[1] = high_fd(fds[1]);
    return fds[0] >= 0 && fds[1] >= 0;
}

/* environ plus NUMBA_DISABLE_JIT=1 (malloc'd array of borrowed strings) */
static char **child_env(void) {
    size_t n = 0;
    while (environ && environ[n]) n++;
    char **env = calloc(n + 2, sizeof *env);
    if (!env) return NULL;
    size_t k = 0;
    for (size_t i = 0; i < n; i++)
        if (strncmp(environ[i], "NUMBA_DISABLE_JIT=", 18) != 0) env[k++] = environ[i];
    env[k++] = "NUMBA_DISABLE_JIT=1";
    return env;
}

static int spawn(Child *ch, const Instance *c, char *err, size_t n_err) {
    int in[2] = {-1, -1}, out[2] = {-1, -1};
    if (!make_pipe(in) || !make_pipe(out)) {
        snprintf(err, n_err, "cannot create pipes for the builder: %s", error_text(errno));
        return 0;
    }
    posix_spawn_file_actions_t fa;
    posix_spawnattr_t attr;
    sigset_t none, defaults;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, in[0], 0);
    posix_spawn_file_actions_adddup2(&fa, out[1], 1);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    posix_spawnattr_init(&attr);
    sigemptyset(&none);
    sigemptyset(&defaults);
    int sigs[] = {SIGPIPE, SIGINT, SIGTERM, SIGHUP, SIGCHLD, SIGQUIT};
    for (size_t k = 0; k < sizeof sigs / sizeof sigs[0]; k++) sigaddset(&defaults, sigs[k]);
    posix_spawnattr_setsigmask(&attr, &none);
    posix_spawnattr_setsigdefault(&attr, &defaults);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
    char pid[32];
    snprintf(pid, sizeof pid, "%ld", (long)getpid());
    char *argv[] = {ch->python, "-I", "-B", "-c", (char *)BOOTSTRAP, c->resources, c->model.runtime_module,
                    c->model.slave_module, c->model.slave_class, pid, NULL};
    char **args = ch->bundled ? argv + 4 : argv; /* the frozen builder: no interpreter options */
    if (ch->bundled) argv[4] = ch->python;
    char **env = child_env();
    int rc = env ? posix_spawn(&ch->pid, ch->python, &fa, &attr, args, env) : ENOMEM;
    free(env);
    posix_spawn_file_actions_destroy(&fa);
    posix_spawnattr_destroy(&attr);
    close(in[0]);
    close(out[1]);
    if (rc != 0) {
        close(in[1]);
        close(out[0]);
        snprintf(err, n_err, "%s: cannot start it: %s", ch->tried, error_text(rc));
        return 0;
    }
    ch->to_child = in[1];
    ch->from_child = out[0];
    fcntl(ch->to_child, F_SETFL, O_NONBLOCK);
    fcntl(ch->from_child, F_SETFL, O_NONBLOCK);
    return 1;
}

/* write without SIGPIPE (blocked for this thread; one raised by this write is consumed) */
static ssize_t quiet_write(int fd, const void *p, size_t n) {
    sigset_t pipe_set, old, pending;
    sigemptyset(&pipe_set);
    sigaddset(&pipe_set, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &pipe_set, &old);
    sigpending(&pending);
    int was_pending = sigismember(&pending, SIGPIPE);
    ssize_t r = write(fd, p, n);
    int e = errno;
    if (r < 0 && e == EPIPE && !was_pending) {
        struct timespec zero = {0, 0};
        sigtimedwait(&pipe_set, NULL, &zero);
    }
    pthread_sigmask(SIG_SETMASK, &old, NULL);
    errno = e;
    return r;
}

/* how the child ended, as text (waits for it, until the deadline; then kills it) */
static void reap(Child *ch, char *out, size_t n) {
    int status = 0;
    pid_t r;
    while ((r = waitpid(ch->pid, &status, WNOHANG)) == 0 && now() < ch->deadline) {
        struct timespec ms = {0, 2000000};
        nanosleep(&ms, NULL);
    }
    if (r == 0) {
        kill(ch->pid, SIGKILL);
        while ((r = waitpid(ch->pid, &status, 0)) < 0 && errno == EINTR) {}
        snprintf(out, n, "it did not end; killed");
    } else if (r < 0) {
        snprintf(out, n, "its exit status is unknown (%s)", error_text(errno)); /* a host that ignores SIGCHLD */
    } else if (WIFEXITED(status)) {
        snprintf(out, n, "it exited with status %d", WEXITSTATUS(status));
    } else {
        snprintf(out, n, "it was killed by signal %d", WIFSIGNALED(status) ? WTERMSIG(status) : 0);
    }
}

/* read one chunk of the plan (the 24-byte header first, then the rest it announces); 0 on EOF or an error */
static int read_some(Child *ch, uint8_t *head, uint8_t **data, size_t *got, size_t *want, char *err, size_t n_err) {
    uint8_t *dst = *data ? *data + *got : head + *got;
    ssize_t r = read(ch->from_child, dst, *want - *got);
    if (r < 0 && (errno == EAGAIN || errno == EINTR)) return 1;
    if (r <= 0) {
        snprintf(err, n_err, "it gave no plan (%zu bytes, then %s)", *got, r == 0 ? "end of output" : error_text(errno));
        return 0;
    }
    *got += (size_t)r;
    if (!*data && *got == CONTAINER_HEADER) {
        uint64_t length;
        memcpy(&length, head + 16, 8);
        if (memcmp(head, "ANCFPLAN", 8) != 0 || length > MAX_PLAN) {
            snprintf(err, n_err, "it wrote something that is not a plan");
            return 0;
        }
        *want = CONTAINER_HEADER + (size_t)length;
        if (!(*data = malloc(*want))) {
            snprintf(err, n_err, "out of memory for a plan of %zu bytes", *want);
            return 0;
        }
        memcpy(*data, head, CONTAINER_HEADER);
    }
    return 1;
}

/* write the request and read the plan, until it is complete, the child ends its output, or the deadline */
static int exchange(Child *ch, const Buf *req, uint8_t **plan, size_t *n_plan, char *err, size_t n_err) {
    size_t written = 0, got = 0, want = CONTAINER_HEADER;
    uint8_t head[CONTAINER_HEADER], *data = NULL;
    while (!data || got < want) {
        double left = ch->deadline - now();
        if (left <= 0) {
            snprintf(err, n_err, "did not answer within %g s (%s)", timeout_seconds(), ENV_TIMEOUT);
            free(data);
            return 0;
        }
        struct pollfd fds[2] = {{ch->from_child, POLLIN, 0}, {ch->to_child, POLLOUT, 0}};
        int r = poll(fds, written < req->n ? 2 : 1, (int)ceil(left * 1000));
        if (r < 0 && errno != EINTR) {
            snprintf(err, n_err, "poll failed: %s", error_text(errno));
            free(data);
            return 0;
        }
        if (r <= 0) continue;
        if (written < req->n && fds[1].revents) {
            ssize_t w = quiet_write(ch->to_child, req->p + written, req->n - written);
            if (w > 0) written += (size_t)w;
            else if (errno != EAGAIN && errno != EINTR) written = req->n; /* it stopped reading: see its output */
        }
        if (fds[0].revents && !read_some(ch, head, &data, &got, &want, err, n_err)) {
            free(data);
            return 0;
        }
    }
    *plan = data;
    *n_plan = want;
    return 1;
}

int builder_run(Instance *c, uint8_t **plan, size_t *n, char *tried, size_t n_tried, char *err, size_t n_err) {
    Child ch;
    memset(&ch, 0, sizeof ch);
    const char *requires = c->model.requires ? c->model.requires : "python3 >= 3.9 with numpy, scipy and numba";
    snprintf(tried, n_tried, "no Python");
    if (!find_bundled(&ch, c->resources) && !find_python(&ch, requires, err, n_err)) return 0;
    snprintf(tried, n_tried, "%s", ch.tried);
    Buf req = {0};
    if (!request(c, &req)) {
        buf_free(&req);
        return snprintf(err, n_err, "out of memory"), 0;
    }
    double start = now();
    ch.deadline = start + timeout_seconds();
    core_log(c, ST_OK, "logEvents", "building the model in a Python process (%s)", ch.tried);
    int ok = spawn(&ch, c, err, n_err);
    char detail[1024] = "", how[128] = "";
    if (ok) {
        ok = exchange(&ch, &req, plan, n, detail, sizeof detail);
        close(ch.to_child); /* end of its stdin: the builder exits */
        close(ch.from_child);
        reap(&ch, how, sizeof how);
        if (!ok && ch.bundled) /* its needs: documentation/index.html (glibc, libstdc++) */
            snprintf(err, n_err, "the builder (%s) %s; %s. See the FMU's documentation/index.html for what it needs "
                     "from the system", ch.tried, detail, how);
        else if (!ok) snprintf(err, n_err, "the builder (%s) %s; %s. It needs %s", ch.tried, detail, how, requires);
    }
    buf_free(&req);
    if (ok) core_log(c, ST_OK, "logEvents", "the builder answered in %.2f s (%zu bytes; %s)", now() - start, *n, how);
    return ok;
}
