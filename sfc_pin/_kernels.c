/* Compiled hot path of sfc_pin: the fuzzy bank Phi, the laws' outer loops, the native plant's
 * step and closed loop, the torque clip and the adaptive laws' estimator, in the callers' units
 * ([rad], [rad/s], [N m], [s]). Twins and rules: docs/performance.md#the-compiled-kernels. */
#define PY_SSIZE_T_CLEAN
#include <Python.h> /* also <string.h> */
#include <structmember.h>
#include <math.h>
#include <stdarg.h>

static PyObject *SettingsError = NULL; /* from sfc_pin.errors, looked up at module init */
#define MAX_JOINTS 4096 /* joints of a plant handle (its M^-1 buffer is n * n doubles) */
#define MAX_ITERATIONS 1000000 /* sweeps of the friction impulse's projected Gauss-Seidel */

enum { E_BANK_NEW, E_BANK_EVAL, E_PHI, E_SFC_ACCEL, E_PD_ACCEL, E_PLANT_NEW, E_PLANT_STEP,
       E_PLANT_RESET, E_CLIP, E_ESTIMATOR_NEW, E_ESTIMATOR_INPUTS, E_ESTIMATOR_STEP,
       E_PLANT_RUN, N_ENTRIES, E_UNCOUNTED = N_ENTRIES };
static const char *const entry_names[N_ENTRIES] = {
    "bank_new", "bank_eval", "phi", "sfc_accel", "pd_accel", "plant_new", "plant_step",
    "plant_reset", "clip", "estimator_new", "estimator_inputs", "estimator_step", "plant_run"};
static unsigned long long ncalls[N_ENTRIES + 1]; /* completed calls; the last slot: uncounted */

/* Raise SettingsError("<fn>: <arg>: <message>", field=arg, value=value or None); returns -1.
 * With `steal` it takes value's reference (NULL: its creation failed, with an error set). */
static int fail_x(int steal, const char *fn, const char *arg, PyObject *value, const char *fmt,
                  ...) {
    va_list va;
    va_start(va, fmt);
    PyObject *detail = steal && value == NULL ? NULL : PyUnicode_FromFormatV(fmt, va);
    va_end(va);
    PyObject *args = detail == NULL ? NULL : Py_BuildValue("(N)", PyUnicode_FromFormat(
                                                               "%s: %s: %U", fn, arg, detail));
    PyObject *kwargs = args == NULL ? NULL : Py_BuildValue("{s:s,s:O}", "field", arg, "value",
                                                           value != NULL ? value : Py_None);
    PyObject *exc = kwargs == NULL ? NULL : PyObject_Call(SettingsError, args, kwargs);
    if (exc != NULL) PyErr_SetObject((PyObject *)Py_TYPE(exc), exc);
    PyObject *refs[] = {detail, args, kwargs, exc, steal ? value : NULL};
    for (int k = 0; k < 5; k++) Py_XDECREF(refs[k]);
    return -1;
}

#define fail(...) fail_x(0, __VA_ARGS__)
#define fail_new(...) fail_x(1, __VA_ARGS__)
#define NOT_FINITE "the acceleration of joint %zd is not finite: e, v, v_d or a_d holds NaN or inf"

/* fail() with a float as the offending value (shown with %R in fmt). */
static int fail_double(const char *fn, const char *arg, double x, const char *fmt) {
    PyObject *value = PyFloat_FromDouble(x);
    return fail_new(fn, arg, value, fmt, value);
}

#ifndef Py_ALWAYS_INLINE /* Python < 3.11 */
#define Py_ALWAYS_INLINE
#endif
#ifdef __GNUC__
#define MAY_BE_UNUSED __attribute__((unused)) /* a body need not use self or held */
#else
#define MAY_BE_UNUSED
#endif
/* Entry point py_<name> (ENTRY) or method estimator_<name> (METHOD), docstring <name>_doc: checks
 * the count of arguments, counts completed calls; its body sees self, fn, args and `held`. */
#define CALLABLE(name, wrapper, label, Self, entry, expected, signature, doc)                     \
    static const char name##_doc[] = #name signature doc;                                         \
    static inline Py_ALWAYS_INLINE PyObject *name##_body(Self *self, const char *fn,              \
                                                         PyObject *const *args, views *held);     \
    static PyObject *wrapper(Self *self, PyObject *const *args, Py_ssize_t nargs) {               \
        if (nargs != expected)                                                                    \
            return fail_new(label, "arguments", PyLong_FromSsize_t(nargs),                        \
                            "expected %zd arguments %s, received %zd", (Py_ssize_t)(expected),    \
                            signature, nargs), NULL;                                              \
        views held;                                                                               \
        held.count = 0;                                                                           \
        PyObject *result = name##_body(self, label, args, &held);                                 \
        release(&held);                                                                           \
        if (result != NULL) ncalls[entry]++;                                                      \
        return result;                                                                            \
    }                                                                                             \
    static inline PyObject *name##_body(Self *self MAY_BE_UNUSED, const char *fn,                 \
                                        PyObject *const *args, views *held MAY_BE_UNUSED)
#define ENTRY(name, ...) CALLABLE(name, py_##name, #name, PyObject, __VA_ARGS__)
#define METHOD(name, ...)                                                                         \
    CALLABLE(name, estimator_##name, "Estimator." #name, EstimatorObject, __VA_ARGS__)
/* The method table's row of an ENTRY (prefix py_) or a METHOD (prefix estimator_). */
#define DEF(prefix, name) {#name, (PyCFunction)(void (*)(void))(prefix##name), METH_FASTCALL, \
                           name##_doc}
#define SIZE_MEMBER(type, name, doc) {#name, T_PYSSIZET, offsetof(type, name), READONLY, doc}
/* Type sfc_pin._kernels.<Name> of Name##Object, freed by name##_dealloc, made by <name>_new. */
#define HANDLE_TYPE(Name, name, flags, doc, ...)                                                  \
    static PyTypeObject Name##Type = {                                                            \
        PyVarObject_HEAD_INIT(NULL, 0)                                                            \
        .tp_name = "sfc_pin._kernels." #Name,                                                     \
        .tp_basicsize = sizeof(Name##Object),                                                     \
        .tp_dealloc = (destructor)name##_dealloc,                                                 \
        .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_DISALLOW_INSTANTIATION | (flags),             \
        .tp_doc = doc,                                                                            \
        __VA_ARGS__}

/* Any number as a float (ints accepted, bools refused; NaN and inf allowed). */
static int get_input(const char *fn, const char *arg, PyObject *obj, double *out) {
    if (PyBool_Check(obj) || !(PyFloat_Check(obj) || PyLong_Check(obj)))
        return fail(fn, arg, obj, "expected a number, received %s", Py_TYPE(obj)->tp_name);
    *out = PyFloat_AsDouble(obj);
    if (*out != -1.0 || !PyErr_Occurred()) return 0;
    PyErr_Clear();
    return fail(fn, arg, obj, "expected a float, received %R", obj);
}

/* A finite number, > 0 (positive) or >= 0. */
static int get_double(const char *fn, const char *arg, PyObject *obj, int positive, double *out) {
    if (get_input(fn, arg, obj, out) < 0) return -1;
    if (isfinite(*out) && *out >= 0 && !(positive && *out == 0)) return 0;
    return fail(fn, arg, obj, "expected a finite number %s 0.0, received %R", positive ? ">" : ">=",
                obj);
}

/* An integer (bools refused) in [lo, hi]. */
static int get_index(const char *fn, const char *arg, PyObject *obj, Py_ssize_t lo,
                     Py_ssize_t hi, Py_ssize_t *out) {
    if (PyBool_Check(obj) || !PyLong_Check(obj))
        return fail(fn, arg, obj, "expected an integer, received %s", Py_TYPE(obj)->tp_name);
    int overflow = 0;
    long long x = PyLong_AsLongLongAndOverflow(obj, &overflow);
    if (x == -1 && PyErr_Occurred()) return -1;
    if (overflow || x < lo || x > hi)
        return fail(fn, arg, obj, "expected an integer in [%zd, %zd], received %R", lo, hi, obj);
    *out = (Py_ssize_t)x;
    return 0;
}

enum { FINITE = 1, NON_NEGATIVE = 2 };

/* The index of the first x[i] not as `want` asks (NaN fails both), or -1. */
static Py_ssize_t first_bad(const double *x, Py_ssize_t n, int want) {
    for (Py_ssize_t i = 0; i < n; i++)
        if (((want & FINITE) && !isfinite(x[i])) || ((want & NON_NEGATIVE) && !(x[i] >= 0)))
            return i;
    return -1;
}

/* Whether the buffer holds float64 values in the machine's byte order. */
static int is_float64(const Py_buffer *view) {
    const char *f = view->format;
    if (f == NULL || view->itemsize != 8) return 0;
    if (f[0] == '@' || f[0] == '=' || f[0] == (PY_BIG_ENDIAN ? '>' : '<') ||
        (PY_BIG_ENDIAN && f[0] == '!'))
        f++;
    return f[0] == 'd' && f[1] == '\0';
}

/* Whether the buffer's length is that of its (1-D or 2-D) shape, computed without overflow. */
static int holds_shape(const Py_buffer *view) {
    Py_ssize_t count = view->shape[0], cols = view->ndim == 2 ? view->shape[1] : 1;
    if (count < 0 || cols < 0 || (cols != 0 && count > PY_SSIZE_T_MAX / 8 / cols)) return 0;
    return view->len == 8 * count * cols;
}

/* Acquire obj as a float64, C-contiguous array of shape (d0[, d1]) (a negative size: any),
 * writable if asked; on success the caller releases `view`. */
static int get_array(const char *fn, const char *arg, PyObject *obj, int ndim, Py_ssize_t d0,
                     Py_ssize_t d1, int writable, Py_buffer *view) {
    int buffer = PyObject_CheckBuffer(obj);
    if (!buffer || PyObject_GetBuffer(obj, view, PyBUF_RECORDS_RO) < 0) {
        PyErr_Clear();
        return fail(fn, arg, (PyObject *)Py_TYPE(obj), buffer ? "expected a float64 array, "
                    "received a %s whose buffer cannot be read" : "expected a float64 array, "
                    "received %s", Py_TYPE(obj)->tp_name);
    }
    int rc = 0;
    if (!is_float64(view)) {
        PyObject *f = PyUnicode_FromString(view->format != NULL ? view->format : "B");
        rc = fail_new(fn, arg, f, "expected float64 values, received format %R", f);
    } else if (view->ndim != ndim || view->shape[0] != (d0 < 0 ? view->shape[0] : d0) ||
               (ndim == 2 && view->shape[1] != (d1 < 0 ? view->shape[1] : d1))) {
        PyObject *m = PyMemoryView_FromBuffer(view);
        PyObject *shape = m == NULL ? NULL : PyObject_GetAttrString(m, "shape");
        Py_XDECREF(m);
        if (d0 < 0 || (ndim == 2 && d1 < 0))
            rc = fail_new(fn, arg, shape, "expected a %d-D array, received shape %R", ndim, shape);
        else if (ndim == 1)
            rc = fail_new(fn, arg, shape, "expected shape (%zd,), received shape %R", d0, shape);
        else
            rc = fail_new(fn, arg, shape, "expected shape (%zd, %zd), received shape %R", d0, d1,
                          shape);
    } else if (!PyBuffer_IsContiguous(view, 'C') || !holds_shape(view)) {
        rc = fail(fn, arg, NULL, "expected a C-contiguous array, received a strided one");
    } else if (writable && view->readonly) {
        rc = fail(fn, arg, NULL, "expected a writable array, received a read-only one");
    }
    if (rc < 0) PyBuffer_Release(view);
    return rc;
}

#define DATA(view) ((double *)(view).buf)
/* The arrays an entry point holds (at most plant_run's 11), released when it returns. */
typedef struct {
    int count;
    Py_buffer b[11];
} views;

static void release(views *v) {
    while (v->count > 0) PyBuffer_Release(&v->b[--v->count]);
}

/* get_array into v's next view: that view, or NULL with an error set. */
static inline Py_ALWAYS_INLINE Py_buffer *take(views *v, const char *fn, const char *arg,
                                               PyObject *obj, int ndim, Py_ssize_t d0,
                                               Py_ssize_t d1, int writable) {
    if (get_array(fn, arg, obj, ndim, d0, d1, writable, &v->b[v->count]) < 0) return NULL;
    return &v->b[v->count++];
}

/* take() `count` arrays, objs[k] of shape (sizes[k],), or (n,) each when sizes is NULL (n < 0:
 * the first's, any); bit k of `writable` marks argument k as an output. The first, or NULL. */
static inline Py_ALWAYS_INLINE Py_buffer *take_vectors(views *v, const char *fn,
                                                       const char *const *names,
                                                       PyObject *const *objs, int count,
                                                       const Py_ssize_t *sizes, Py_ssize_t n,
                                                       unsigned writable) {
    Py_buffer *first = &v->b[v->count];
    for (int k = 0; k < count; k++) {
        Py_buffer *b = take(v, fn, names[k], objs[k], 1, sizes != NULL ? sizes[k] : n, 0,
                            (writable >> k) & 1u);
        if (b == NULL) return NULL;
        if (n < 0) n = b->shape[0];
    }
    return first;
}

/* One joint's phi: nodes of the error (m1) and its rate (m2), table m1 x m2, all at nodes_e. */
typedef struct {
    Py_ssize_t m1, m2;
    double *nodes_e, *nodes_r, *table;
} joint_table;

typedef struct {
    PyObject_HEAD
    Py_ssize_t n;
    joint_table *joints;
} BankObject;

static void bank_dealloc(BankObject *self) {
    for (Py_ssize_t j = 0; self->joints != NULL && j < self->n; j++)
        PyMem_Free(self->joints[j].nodes_e);
    PyMem_Free(self->joints);
    PyObject_Free(self);
}

static PyMemberDef bank_members[] = {
    SIZE_MEMBER(BankObject, n, "Number of joints."),
    {NULL, 0, 0, 0, NULL},
};

HANDLE_TYPE(Bank, bank, 0, "The copied, validated tables of n joints' phi (built by bank_new).",
            .tp_members = bank_members);

/* Cell of x on nodes[0..m-1], clamped: index i of the left node and weight w of the right one,
 * as sfc_pin.fuzzy.membership.NodeStack.cell computes them. */
static inline void locate(const double *nodes, Py_ssize_t m, double x, Py_ssize_t *i, double *w) {
    if (x <= nodes[0]) { *i = 0; *w = 0.0; return; }
    if (x >= nodes[m - 1]) { *i = m - 2; *w = 1.0; return; }
    Py_ssize_t k = 0;
    while (k < m - 2 && x > nodes[k + 1]) k++;
    *i = k;
    *w = (x - nodes[k]) / (nodes[k + 1] - nodes[k]);
}

/* phi of one joint (eq. 8 as bilinear interpolation, constant beyond the grid); NaN in, NaN out. */
static inline double joint_phi(const joint_table *t, double x, double y) {
    if (isnan(x) || isnan(y)) return NAN;
    Py_ssize_t a, b;
    double u, w;
    locate(t->nodes_e, t->m1, x, &a, &u);
    locate(t->nodes_r, t->m2, y, &b, &w);
    const double *r0 = t->table + a * t->m2, *r1 = r0 + t->m2;
    double s0 = (1.0 - w) * r0[b] + w * r0[b + 1];
    double s1 = (1.0 - w) * r1[b] + w * r1[b + 1];
    return (1.0 - u) * s0 + u * s1;
}

/* Joint j's (nodes_e, nodes_r, table) in `triple`, viewed in v, checked, copied into t. */
static int copy_arrays(const char *fn, Py_ssize_t j, PyObject *item, PyObject *triple, views *v,
                       joint_table *t) {
    static const char *const names[] = {"nodes_e", "nodes_r", "table"};
    PyObject *const *a = &PyTuple_GET_ITEM(triple, 0);
    Py_buffer *b = v->b;
    if (PyTuple_GET_SIZE(triple) != 3)
        return fail(fn, "tables", item, "joint %zd: expected 3 arrays (nodes_e, nodes_r, table), "
                    "received %zd", j, PyTuple_GET_SIZE(triple));
    for (int k = 0; k < 2; k++)
        if (take(v, fn, names[k], a[k], 1, -1, 0, 0) == NULL) return -1;
    Py_ssize_t m1 = b[0].shape[0], m2 = b[1].shape[0];
    if (m1 < 2 || m2 < 2) {
        PyObject *sizes = Py_BuildValue("(nn)", m1, m2);
        return fail_new(fn, "tables", sizes, "joint %zd: expected at least 2 nodes per input, "
                        "received %R", j, sizes);
    }
    for (int k = 0; k < 2; k++)
        for (Py_ssize_t i = 0; i < b[k].shape[0]; i++)
            if (!isfinite(DATA(b[k])[i]) || (i > 0 && !(DATA(b[k])[i] > DATA(b[k])[i - 1])))
                return fail(fn, names[k], a[k], isfinite(DATA(b[k])[i]) ? "expected strictly "
                            "increasing nodes, received %R" : "expected finite nodes, received %R",
                            a[k]);
    if (take(v, fn, names[2], a[2], 2, m1, m2, 0) == NULL) return -1;
    size_t bytes = (size_t)b[0].len + (size_t)b[1].len; /* each < PY_SSIZE_T_MAX */
    if (first_bad(DATA(b[2]), m1 * m2, FINITE) >= 0) /* the buffer holds m1 * m2 values */
        return fail(fn, "table", a[2], "joint %zd: expected finite values, received %R", j, a[2]);
    if (bytes > (size_t)(PY_SSIZE_T_MAX - b[2].len))
        return fail(fn, "tables", item, "the tables are too large");
    if ((t->nodes_e = PyMem_Malloc(bytes + (size_t)b[2].len)) == NULL)
        return PyErr_NoMemory(), -1;
    t->m1 = m1;
    t->m2 = m2;
    t->nodes_r = (double *)memcpy(t->nodes_e, b[0].buf, (size_t)b[0].len) + m1;
    t->table = (double *)memcpy(t->nodes_r, b[1].buf, (size_t)b[1].len) + m2;
    memcpy(t->table, b[2].buf, (size_t)b[2].len);
    return 0;
}

/* Joint j's (nodes_e, nodes_r, table) from item, checked, copied into t. */
static int copy_joint(const char *fn, Py_ssize_t j, PyObject *item, joint_table *t) {
    if (!PyList_Check(item) && !PyTuple_Check(item))
        return fail(fn, "tables", item, "joint %zd: expected (nodes_e, nodes_r, table), "
                    "received %s", j, Py_TYPE(item)->tp_name);
    PyObject *triple = PySequence_Tuple(item);
    if (triple == NULL) return -1;
    views v = {.count = 0};
    int rc = copy_arrays(fn, j, item, triple, &v, t);
    release(&v);
    Py_DECREF(triple); /* the views held the arrays */
    return rc;
}

ENTRY(bank_new, E_BANK_NEW, 1, "(tables)",
      " -> Bank: copy per joint (nodes_e, nodes_r, table), checked.") {
    if (!PyList_Check(args[0]) && !PyTuple_Check(args[0]))
        return fail(fn, "tables", args[0], "expected a list of (nodes_e, nodes_r, table), "
                    "received %s", Py_TYPE(args[0])->tp_name), NULL;
    PyObject *tables = PySequence_Tuple(args[0]); /* a copy: no change during the checks */
    if (tables == NULL) return NULL;
    Py_ssize_t n = PyTuple_GET_SIZE(tables);
    BankObject *bank = NULL;
    if (n < 1 || n > PY_SSIZE_T_MAX / (Py_ssize_t)sizeof(joint_table))
        fail(fn, "tables", tables, "expected at least one joint's tables, received %zd", n);
    else if ((bank = PyObject_New(BankObject, &BankType)) != NULL) {
        bank->n = n;
        bank->joints = PyMem_Calloc((size_t)n, sizeof(joint_table)); /* dealloc frees each */
        if (bank->joints == NULL) PyErr_NoMemory();
        for (Py_ssize_t j = 0; bank != NULL && j < n; j++)
            if (bank->joints == NULL ||
                copy_joint(fn, j, PyTuple_GET_ITEM(tables, j), &bank->joints[j]) < 0)
                Py_CLEAR(bank);
    }
    Py_DECREF(tables);
    return (PyObject *)bank;
}

static BankObject *get_bank(const char *fn, PyObject *obj) {
    if (Py_IS_TYPE(obj, &BankType)) return (BankObject *)obj;
    return fail(fn, "bank", (PyObject *)Py_TYPE(obj), "expected a Bank from bank_new, received %s",
                Py_TYPE(obj)->tp_name), NULL;
}

ENTRY(bank_eval, E_BANK_EVAL, 4, "(bank, e, de, out)",
      " -> out: out_j = phi_j(e_j, de_j), shape (n,).") {
    static const char *const names[] = {"e", "de", "out"};
    BankObject *bank = get_bank(fn, args[0]);
    if (bank == NULL) return NULL;
    Py_buffer *v = take_vectors(held, fn, names, args + 1, 3, NULL, bank->n, 4u);
    if (v == NULL) return NULL;
    const double *e = DATA(v[0]), *de = DATA(v[1]);
    double *out = DATA(v[2]);
    for (Py_ssize_t j = 0; j < bank->n; j++) out[j] = joint_phi(&bank->joints[j], e[j], de[j]);
    return Py_NewRef(args[3]);
}

ENTRY(phi, E_PHI, 4, "(bank, j, e, de)", " -> float: joint j's phi at scalars.") {
    BankObject *bank = get_bank(fn, args[0]);
    Py_ssize_t j;
    double e, de;
    if (bank == NULL || get_index(fn, "j", args[1], 0, bank->n - 1, &j) < 0 ||
        get_input(fn, "e", args[2], &e) < 0 || get_input(fn, "de", args[3], &de) < 0)
        return NULL;
    return PyFloat_FromDouble(joint_phi(&bank->joints[j], e, de));
}

/* out = a_d + Phi(e, v_d - v): the first joint whose out, e or rate is not finite, or -1. */
static Py_ssize_t sfc_outer(const BankObject *bank, double *out, const double *e, const double *v,
                            const double *vd, const double *ad) {
    Py_ssize_t bad = -1;
    for (Py_ssize_t j = 0; j < bank->n; j++) {
        double x = e[j], rate = vd[j] - v[j], a = ad[j]; /* read all before out may alias */
        out[j] = a + joint_phi(&bank->joints[j], x, rate);
        /* phi is constant beyond the outer nodes: an infinite input can give a finite out */
        if (bad < 0 && !(isfinite(x) && isfinite(rate) && isfinite(out[j]))) bad = j;
    }
    return bad;
}

ENTRY(sfc_accel, E_SFC_ACCEL, 6, "(bank, out, e, v, v_d, a_d)",
      " -> out = a_d + Phi(e, v_d - v).") {
    static const char *const names[] = {"out", "e", "v", "v_d", "a_d"};
    BankObject *bank = get_bank(fn, args[0]);
    if (bank == NULL) return NULL;
    Py_buffer *b = take_vectors(held, fn, names, args + 1, 5, NULL, bank->n, 1u);
    if (b == NULL) return NULL;
    Py_ssize_t bad = sfc_outer(bank, DATA(b[0]), DATA(b[1]), DATA(b[2]), DATA(b[3]), DATA(b[4]));
    if (bad >= 0) return fail_new(fn, "out", PyLong_FromSsize_t(bad), NOT_FINITE, bad), NULL;
    return Py_NewRef(args[1]);
}

ENTRY(pd_accel, E_PD_ACCEL, 7, "(kp, kv, out, e, v, v_d, a_d)",
      " -> out = a_d + kp e + kv (v_d - v).") {
    static const char *const names[] = {"kp", "kv", "out", "e", "v", "v_d", "a_d"};
    Py_buffer *b = take_vectors(held, fn, names, args, 7, NULL, -1, 4u);
    if (b == NULL) return NULL;
    Py_ssize_t n = b[0].shape[0];
    for (int k = 0; k < 2; k++)
        if (first_bad(DATA(b[k]), n, FINITE) >= 0)
            return fail(fn, names[k], args[k], "expected finite gains, received %R", args[k]), NULL;
    const double *kp = DATA(b[0]), *kv = DATA(b[1]);
    double *out = DATA(b[2]);
    const double *e = DATA(b[3]), *v = DATA(b[4]), *vd = DATA(b[5]), *ad = DATA(b[6]);
    for (Py_ssize_t i = 0; i < n; i++) out[i] = ad[i] + kp[i] * e[i] + kv[i] * (vd[i] - v[i]);
    Py_ssize_t bad = first_bad(out, n, FINITE);
    if (bad >= 0) return fail_new(fn, "out", PyLong_FromSsize_t(bad), NOT_FINITE, bad), NULL;
    return Py_NewRef(args[2]);
}

/* Rows of a plant's (ROWS, n) workspace, read-only row views in Python: RK4 stage s's (q, v, tau)
 * in rows 3 s to 3 s + 2, the state after a step (Plant.q, Plant.v), plant_run's inputs E to A. */
enum { RQ, RV, RT1, RQ2, RV2, RT2, RQ3, RV3, RT3, RQ4, RV4, RT4, RQN, RVN, RE, RVD, RAD, RA,
       ROWS };

/* Private buffers of n doubles each, then M^-1 and three scratch matrices (n x n each). */
enum { PFV, PFC, PFSP, PFSN, PTAU0, PTAU, PA1, PA2, PA3, PA4, PDQ, PPOS, PNEG, PF, PDV, PVFREE,
       PRIVATE };

typedef struct {
    PyObject_HEAD
    Py_ssize_t n;
    PyObject *aba, *minverse; /* aba(model, data, q, v, tau), minverse(model, data, q) */
    PyObject *model, *data;
    PyObject *work;           /* the workspace array; its buffer is held: no resize, no free */
    Py_buffer view;
    int busy, dry;            /* a step is running (no re-entry from a callable); dry friction */
    PyObject *rows[ROWS];     /* read-only views of the workspace rows */
    double *mem;              /* PRIVATE * n + 4 n * n doubles */
    double vs, tol;
    Py_ssize_t iterations, steps, impulse_steps, redone_steps, aba_calls, minverse_calls;
} PlantObject;

#define PLANT_REFS(p) {(p)->aba, (p)->minverse, (p)->model, (p)->data, (p)->work} /* not rows */

static int plant_traverse(PlantObject *self, visitproc visit, void *arg) {
    PyObject *refs[] = PLANT_REFS(self);
    for (int k = 0; k < 5; k++) Py_VISIT(refs[k]);
    for (int r = 0; r < ROWS; r++) Py_VISIT(self->rows[r]);
    return 0;
}

static void plant_dealloc(PlantObject *self) {
    PyObject *refs[] = PLANT_REFS(self);
    PyObject_GC_UnTrack(self);
    PyBuffer_Release(&self->view); /* a no-op when not held */
    for (int r = 0; r < ROWS; r++) Py_XDECREF(self->rows[r]);
    for (int k = 4; k >= 0; k--) Py_XDECREF(refs[k]);
    PyMem_Free(self->mem);
    PyObject_GC_Del(self);
}

#define ROW_MEMBER(name, r, doc)                                                                  \
    {name, T_OBJECT, offsetof(PlantObject, rows) + (r) * sizeof(PyObject *), READONLY, doc}

static PyMemberDef plant_members[] = {
    ROW_MEMBER("q", RQN, "Configuration after the last step (read-only view)."),
    ROW_MEMBER("v", RVN, "Velocity [rad/s] after the last step (read-only view)."),
    SIZE_MEMBER(PlantObject, n, "Number of joints."),
    SIZE_MEMBER(PlantObject, steps, "Steps taken."),
    SIZE_MEMBER(PlantObject, impulse_steps, "Steps that resolved stick/slip with an M^-1."),
    SIZE_MEMBER(PlantObject, redone_steps,
                "Sliding steps redone because a joint stopped or reversed."),
    SIZE_MEMBER(PlantObject, aba_calls, "Calls of the acceleration callable."),
    SIZE_MEMBER(PlantObject, minverse_calls, "Calls of the M^-1 callable."),
    {NULL, 0, 0, 0, NULL},
};

HANDLE_TYPE(Plant, plant, Py_TPFLAGS_HAVE_GC,
            "A plant's friction parameters, callables and workspace (built by plant_new).",
            .tp_traverse = (traverseproc)plant_traverse, .tp_members = plant_members);

#define ROW(p, r) (DATA((p)->view) + (Py_ssize_t)(r) * (p)->n)
#define PRIV(p, k) ((p)->mem + (Py_ssize_t)(k) * (p)->n)

/* Stribeck bounds of the dry friction against + and - motion at speed v. */
static inline void stribeck(const PlantObject *p, Py_ssize_t i, double v, double *pos,
                            double *neg) {
    double r = v / p->vs, decay = exp(-r * r), fc = PRIV(p, PFC)[i];
    *pos = fc + (PRIV(p, PFSP)[i] - fc) * decay;
    *neg = fc + (PRIV(p, PFSN)[i] - fc) * decay;
}

/* Copy callable(args)'s result, checked as `what` of fn (shape (n,) or (n, n)), into out. */
static int call_into(const char *fn, PyObject *callable, PyObject *const *args, size_t nargs,
                     const char *what, int ndim, Py_ssize_t n, double *out) {
    PyObject *r = PyObject_Vectorcall(callable, args, nargs, NULL);
    if (r == NULL) return -1;
    Py_buffer b;
    int rc = get_array(fn, what, r, ndim, n, n, 0, &b);
    if (rc == 0) {
        memmove(out, b.buf, (size_t)b.len);
        PyBuffer_Release(&b);
    }
    Py_DECREF(r);
    return rc;
}

/* fn(model, data, the rows first to first + nrows - 1) into out (see call_into), counted. */
static int callback(PlantObject *p, PyObject *fn, Py_ssize_t *calls, const char *what, int first,
                    int nrows, int ndim, double *out) {
    PyObject *args[5] = {p->model, p->data, NULL, NULL, NULL};
    for (int k = 0; k < nrows; k++) args[2 + k] = p->rows[first + k];
    (*calls)++;
    return call_into("plant_step", fn, args, (size_t)(2 + nrows), what, ndim, p->n, out);
}

/* The acceleration of the RK4 stage whose (q, v, tau) are the rows first to first + 2. */
#define ACCEL(p, first, out) callback(p, (p)->aba, &(p)->aba_calls, "aba result", first, 3, 1, out)

/* RK4 of the smooth dynamics under the stage torque PTAU: v_new into VN, dq into PDQ; sets
 * *kept when no joint's velocity changed sign. Stage s's acceleration is PA1 + s. */
static int rk4(PlantObject *p, double h, int *kept) {
    Py_ssize_t n = p->n;
    const double *q = ROW(p, RQ), *v = ROW(p, RV), *tau = PRIV(p, PTAU), *fv = PRIV(p, PFV);
    double *t1 = ROW(p, RT1);
    for (Py_ssize_t i = 0; i < n; i++) t1[i] = tau[i] - fv[i] * v[i];
    for (int s = 0; s < 3; s++) { /* stage s's acceleration, then stage s + 1's inputs */
        const double *vs = ROW(p, 3 * s + 1), *as = PRIV(p, PA1 + s);
        double *qn = ROW(p, 3 * s + 3), *vn = ROW(p, 3 * s + 4), *tn = ROW(p, 3 * s + 5);
        double c = s == 2 ? h : 0.5 * h;
        if (ACCEL(p, 3 * s, PRIV(p, PA1 + s)) < 0) return -1;
        for (Py_ssize_t i = 0; i < n; i++) {
            qn[i] = q[i] + c * vs[i];
            vn[i] = v[i] + c * as[i];
            tn[i] = tau[i] - fv[i] * vn[i];
        }
    }
    if (ACCEL(p, RQ4, PRIV(p, PA4)) < 0) return -1;
    const double *a1 = PRIV(p, PA1), *a2 = PRIV(p, PA2), *a3 = PRIV(p, PA3), *a4 = PRIV(p, PA4);
    const double *v2 = ROW(p, RV2), *v3 = ROW(p, RV3), *v4 = ROW(p, RV4);
    double *vn = ROW(p, RVN), *dq = PRIV(p, PDQ), k = h / 6.0;
    *kept = 1;
    for (Py_ssize_t i = 0; i < n; i++) {
        vn[i] = v[i] + k * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        dq[i] = k * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
        if (!(vn[i] * v[i] > 0)) *kept = 0;
    }
    return 0;
}

/* c = a b for n x n row-major matrices. */
static void matmul(Py_ssize_t n, const double *a, const double *b, double *c) {
    for (Py_ssize_t i = 0; i < n; i++)
        for (Py_ssize_t j = 0; j < n; j++) {
            double s = 0.0;
            for (Py_ssize_t k = 0; k < n; k++) s += a[i * n + k] * b[k * n + j];
            c[i * n + j] = s;
        }
}

/* out = d I - x / div for n x n matrices (out may be x). */
static void diagonal_minus(Py_ssize_t n, double d, const double *x, double div, double *out) {
    for (Py_ssize_t k = 0; k < n * n; k++) out[k] = -x[k] / div;
    for (Py_ssize_t i = 0; i < n; i++) out[i * n + i] += d;
}

/* Row i of the n x n matrix g times f. */
static inline double row_dot(const double *g, const double *f, Py_ssize_t n, Py_ssize_t i) {
    double s = 0.0;
    for (Py_ssize_t j = 0; j < n; j++) s += g[i * n + j] * f[j];
    return s;
}

/* g = M^-1 becomes P(X) M^-1, X = h M^-1 D, P(X) = I - X/2 + X^2/6 - X^3/24, unless D = 0 or
 * the product is not positive definite (docs/simulation.md#the-native-plants-step). */
static void damp_delassus(PlantObject *p, double h, double *g) {
    Py_ssize_t n = p->n, nn = n * n;
    const double *fv = PRIV(p, PFV);
    int any = 0;
    for (Py_ssize_t i = 0; i < n; i++) any |= fv[i] != 0.0;
    if (!any) return;
    double *x = g + nn, *a = g + 2 * nn, *b = g + 3 * nn;
    for (Py_ssize_t i = 0; i < n; i++)
        for (Py_ssize_t j = 0; j < n; j++) x[i * n + j] = h * g[i * n + j] * fv[j];
    diagonal_minus(n, 1.0 / 6.0, x, 24.0, a);
    matmul(n, x, a, b);
    diagonal_minus(n, 0.5, b, 1.0, b);
    matmul(n, x, b, a);
    diagonal_minus(n, 1.0, a, 1.0, a);
    matmul(n, a, g, b);
    for (Py_ssize_t j = 0; j < n; j++) { /* Cholesky of b's upper triangle, in a */
        double d = b[j * n + j];
        for (Py_ssize_t k = 0; k < j; k++) d -= a[k * n + j] * a[k * n + j];
        if (!(d > 0.0)) return;
        a[j * n + j] = sqrt(d);
        for (Py_ssize_t i = j + 1; i < n; i++) {
            double e = b[j * n + i];
            for (Py_ssize_t k = 0; k < j; k++) e -= a[k * n + j] * a[k * n + i];
            a[j * n + i] = e / a[j * n + j];
        }
    }
    memcpy(g, b, (size_t)nn * sizeof(double));
}

/* The dry friction of a step as an impulse on VN and PDQ: per joint a friction in [-neg, pos]
 * that stops it if it can (stick), else the bound (slip), by projected Gauss-Seidel. */
static int impulse(PlantObject *p, double h) {
    Py_ssize_t n = p->n;
    const double *v0 = ROW(p, RV);
    double *vn = ROW(p, RVN), *dq = PRIV(p, PDQ);
    double *pos = PRIV(p, PPOS), *neg = PRIV(p, PNEG), *f = PRIV(p, PF), *dv = PRIV(p, PDV),
           *vfree = PRIV(p, PVFREE), *g = PRIV(p, PRIVATE);
    if (callback(p, p->minverse, &p->minverse_calls, "computeMinverse result", RQ, 1, 2, g) < 0)
        return -1;
    damp_delassus(p, h, g);
    for (Py_ssize_t i = 0; i < n; i++) {
        stribeck(p, i, v0[i], &pos[i], &neg[i]);
        vfree[i] = vn[i];
        f[i] = vn[i] > 0 ? pos[i] : (vn[i] < 0 ? -neg[i] : 0.0);
    }
    int reversal = 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        dv[i] = -h * row_dot(g, f, n, i);
        if (!((vfree[i] + dv[i]) * vfree[i] > 0)) reversal = 1;
    }
    if (reversal) {
        for (Py_ssize_t k = 0; k < n * n; k++) g[k] *= h;
        for (Py_ssize_t it = 0; it < p->iterations; it++) {
            double change = 0.0;
            for (Py_ssize_t i = 0; i < n; i++) {
                double s = row_dot(g, f, n, i), gii = g[i * n + i];
                double fi = (vfree[i] - (s - gii * f[i])) / gii; /* joint i's own friction */
                if (-neg[i] > fi) fi = -neg[i];
                if (pos[i] < fi) fi = pos[i];
                double d = fabs(fi - f[i]);
                if (d > change) change = d;
                f[i] = fi;
            }
            if (change < p->tol) break;
        }
        for (Py_ssize_t i = 0; i < n; i++) dv[i] = -row_dot(g, f, n, i);
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        int stuck = reversal && f[i] > -neg[i] && f[i] < pos[i];
        if (stuck) dv[i] = -vfree[i];
        vn[i] = vfree[i] + dv[i];
        dq[i] = dq[i] + 0.5 * h * dv[i];
        if (stuck) dq[i] = 0.5 * h * v0[i];
    }
    return 0;
}

/* Fill the zeroed handle p from plant_new's arguments, with its workspace and row views. */
static int plant_init(PlantObject *p, const char *fn, PyObject *const *args, views *held) {
    static const char *const names[] = {"viscous", "coulomb", "static_pos", "static_neg"};
    for (int k = 0; k < 2; k++)
        if (!PyCallable_Check(args[k]))
            return fail(fn, k == 0 ? "aba" : "minverse", args[k], "expected a callable, "
                        "received %s", Py_TYPE(args[k])->tp_name);
    if (get_double(fn, "stribeck_velocity", args[8], 1, &p->vs) < 0 ||
        get_index(fn, "iterations", args[9], 1, MAX_ITERATIONS, &p->iterations) < 0 ||
        get_double(fn, "tolerance", args[10], 0, &p->tol) < 0)
        return -1;
    Py_buffer *b = take(held, fn, names[0], args[4], 1, -1, 0, 0);
    if (b == NULL) return -1;
    Py_ssize_t n = p->n = b->shape[0];
    if (n < 1 || n > MAX_JOINTS)
        return fail_new(fn, "viscous", PyLong_FromSsize_t(n), "expected 1 to %d joints, "
                        "received %zd", MAX_JOINTS, n);
    if (take_vectors(held, fn, names + 1, args + 5, 3, NULL, n, 0u) == NULL) return -1;
    for (int k = 0; k < 4; k++)
        if (first_bad(DATA(b[k]), n, FINITE | NON_NEGATIVE) >= 0)
            return fail(fn, names[k], args[4 + k], "expected finite values >= 0, received %R",
                        args[4 + k]);
    PyObject **refs[] = {&p->aba, &p->minverse, &p->model, &p->data};
    for (int k = 0; k < 4; k++) *refs[k] = Py_NewRef(args[k]);
    if ((p->mem = PyMem_Calloc((size_t)(PRIVATE * n + 4 * n * n), sizeof(double))) == NULL)
        return PyErr_NoMemory(), -1;
    for (int k = 0; k < 4; k++) memcpy(PRIV(p, PFV + k), b[k].buf, (size_t)n * sizeof(double));
    for (Py_ssize_t i = 0; i < 3 * n; i++) /* Coulomb or break-away friction */
        p->dry |= PRIV(p, PFC)[i] != 0.0;
    PyObject *numpy = PyImport_ImportModule("numpy");
    if (numpy == NULL) return -1;
    p->work = PyObject_CallMethod(numpy, "zeros", "((nn))", (Py_ssize_t)ROWS, n);
    Py_DECREF(numpy);
    if (p->work == NULL || get_array(fn, "workspace", p->work, 2, ROWS, n, 1, &p->view) < 0)
        return -1;
    PyObject *done = PyObject_CallMethod(p->work, "setflags", "(O)", Py_False);
    if (done == NULL) return -1;
    Py_DECREF(done);
    for (int r = 0; r < ROWS; r++) {
        Py_buffer rb; /* the view must be exactly row r of the held buffer */
        if ((p->rows[r] = PySequence_GetItem(p->work, r)) == NULL ||
            get_array(fn, "workspace row", p->rows[r], 1, n, 0, 0, &rb) < 0)
            return -1;
        int same = rb.buf == (void *)ROW(p, r);
        PyBuffer_Release(&rb);
        if (!same) return fail(fn, "workspace row", p->rows[r], "is not a view of the workspace");
    }
    return 0;
}

ENTRY(plant_new, E_PLANT_NEW, 11, "(aba, minverse, model, data, viscous, coulomb, static_pos, "
      "static_neg, stribeck_velocity, iterations, tolerance)", " -> Plant.") {
    PlantObject *p = (PlantObject *)PyType_GenericAlloc(&PlantType, 0); /* zeroed, tracked */
    if (p != NULL && plant_init(p, fn, args, held) < 0) Py_CLEAR(p);
    return (PyObject *)p;
}

static PlantObject *get_plant(const char *fn, PyObject *obj) {
    if (!Py_IS_TYPE(obj, &PlantType))
        return fail(fn, "plant", (PyObject *)Py_TYPE(obj), "expected a Plant from plant_new, "
                    "received %s", Py_TYPE(obj)->tp_name), NULL;
    if (((PlantObject *)obj)->busy)
        return fail(fn, "plant", obj, "a step of this plant is running (re-entrant call)"), NULL;
    return (PlantObject *)obj;
}

static int step(PlantObject *p, double h) {
    Py_ssize_t n = p->n;
    const double *v = ROW(p, RV), *tau0 = PRIV(p, PTAU0);
    double *tau = PRIV(p, PTAU);
    int sliding = p->dry, kept = 0;
    for (Py_ssize_t i = 0; i < n; i++)
        if (v[i] == 0.0) sliding = 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        tau[i] = tau0[i];
        if (sliding) { /* every joint moving: the sliding friction is a torque within RK4 */
            double pos, neg;
            stribeck(p, i, v[i], &pos, &neg);
            tau[i] -= v[i] > 0 ? pos : -neg;
        }
    }
    if (rk4(p, h, &kept) < 0) return -1;
    if (!sliding || !kept) {
        if (sliding) { /* a joint stopped or reversed: redo the step with the impulse */
            p->redone_steps++;
            memcpy(tau, tau0, (size_t)n * sizeof(double));
            if (rk4(p, h, &kept) < 0) return -1;
        }
        if (p->dry) {
            p->impulse_steps++;
            if (impulse(p, h) < 0) return -1;
        }
    }
    const double *q = ROW(p, RQ), *dq = PRIV(p, PDQ);
    double *qn = ROW(p, RQN);
    for (Py_ssize_t i = 0; i < n; i++) qn[i] = q[i] + dq[i];
    p->steps++;
    return 0;
}

/* max |v| of the state after the last step; inf when q or v is not finite. */
static double state_speed(const PlantObject *p) {
    const double *qn = ROW(p, RQN), *vn = ROW(p, RVN);
    double top = 0.0;
    for (Py_ssize_t i = 0; i < p->n; i++) {
        double m = fabs(vn[i]);
        if (!isfinite(m) || !isfinite(qn[i])) return INFINITY;
        if (m > top) top = m;
    }
    return top;
}

/* A step of h [s] under tau into plant.q, plant.v; speed: max |v| after it (inf: not finite). */
ENTRY(plant_step, E_PLANT_STEP, 5, "(plant, q, v, tau, h)",
      " -> speed: one RK4 + dry-friction step.") {
    static const char *const names[] = {"q", "v", "tau"};
    PlantObject *p = get_plant(fn, args[0]);
    double h;
    Py_buffer *b;
    if (p == NULL || get_double(fn, "h", args[4], 1, &h) < 0 ||
        (b = take_vectors(held, fn, names, args + 1, 3, NULL, p->n, 0u)) == NULL)
        return NULL;
    memmove(ROW(p, RQ), b[0].buf, (size_t)b[0].len); /* q and v may be the plant's own rows */
    memmove(ROW(p, RV), b[1].buf, (size_t)b[1].len);
    memmove(PRIV(p, PTAU0), b[2].buf, (size_t)b[2].len);
    release(held); /* copied: nothing the callables do can touch them now */
    p->busy = 1;
    int rc = step(p, h);
    p->busy = 0;
    return rc < 0 ? NULL : PyFloat_FromDouble(state_speed(p));
}

ENTRY(plant_reset, E_PLANT_RESET, 1, "(plant)", ": zero its counters.") {
    PlantObject *p = get_plant(fn, args[0]);
    if (p == NULL) return NULL;
    p->steps = p->impulse_steps = p->redone_steps = p->aba_calls = p->minverse_calls = 0;
    Py_RETURN_NONE;
}

/* The clip's verdict `state` (0 none clipped, 1 some, -1 a NaN: sticky) after t against lim. */
static int clip_verdict(int state, double t, double lim) {
    if (isnan(t)) return -1;
    return state == 0 && (t > lim || t < -lim) ? 1 : state;
}

/* out = x when a value is NaN; limit >= 0 (inf allowed), all of shape (n,). */
ENTRY(clip, E_CLIP, 4, "(out, cmd, x, limit)",
      " -> 1 clipped, 0 not, -1 NaN: cmd = x, out = clip(x, +-limit).") {
    static const char *const names[] = {"out", "cmd", "x", "limit"};
    Py_buffer *b = take_vectors(held, fn, names, args, 4, NULL, -1, 3u);
    if (b == NULL) return NULL;
    Py_ssize_t n = b[0].shape[0], bad = first_bad(DATA(b[3]), n, NON_NEGATIVE);
    double *out = DATA(b[0]), *cmd = DATA(b[1]);
    const double *x = DATA(b[2]), *limit = DATA(b[3]);
    if (bad >= 0)
        return fail_double(fn, "limit", limit[bad], "expected limits >= 0 (inf allowed), "
                           "received %R"), NULL;
    int result = 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        double xi = x[i], lim = limit[i]; /* read before cmd or out may alias x */
        result = clip_verdict(result, xi, lim);
        cmd[i] = xi;
        out[i] = xi > lim ? lim : xi < -lim ? -lim : xi;
    }
    if (result < 0) memmove(out, cmd, (size_t)n * sizeof(double));
    return PyLong_FromLong(result);
}

/* One sample k of plant_run: 0 done, 1 the law refused its inputs (or its torque is NaN),
 * 2 stop asked, 3 diverged, -1 an error set. */
static int run_sample(PlantObject *p, PyObject *const *law, double *const *d, double *const *r,
                      PyObject *cmd_rows, const double *limit, const double *bounds,
                      Py_ssize_t k, Py_ssize_t steps, double h, double max_speed,
                      PyObject *on_stop, PyObject *stop) {
    Py_ssize_t n = p->n, at = k * n;
    size_t bytes = (size_t)n * sizeof(double);
    double *q = ROW(p, RQN), *v = ROW(p, RVN), *e = ROW(p, RE), *tau = PRIV(p, PTAU0);
    memcpy(r[0] + at, q, bytes);
    memcpy(r[1] + at, v, bytes);
    for (Py_ssize_t i = 0; i < n; i++) e[i] = d[0][at + i] - q[i]; /* pin.difference */
    PyObject *a = NULL;
    if (Py_IS_TYPE(law[0], &BankType)) { /* sfc_accel's outer loop, without its call */
        if (sfc_outer((BankObject *)law[0], ROW(p, RA), e, v, d[1] + at, d[2] + at) >= 0)
            return 1;
        a = Py_NewRef(p->rows[RA]);
    } else {
        memcpy(ROW(p, RVD), d[1] + at, bytes);
        memcpy(ROW(p, RAD), d[2] + at, bytes);
        PyObject *inputs[4] = {p->rows[RE], p->rows[RVN], p->rows[RVD], p->rows[RAD]};
        a = PyObject_Vectorcall(law[0], inputs, 4, NULL);
    }
    if (a == NULL) { /* what TrackingController.torque turns into its refusal */
        if (!PyErr_ExceptionMatches(PyExc_ValueError) &&
            !PyErr_ExceptionMatches(PyExc_TypeError) &&
            !PyErr_ExceptionMatches(PyExc_AttributeError)) return -1;
        PyErr_Clear();
        return 1;
    }
    PyObject *rnea_args[5] = {law[2], law[3], p->rows[RQN], p->rows[RVN], a};
    int rc = call_into("plant_run", law[1], rnea_args, 5, "rnea result", 1, n, r[2] + at);
    Py_DECREF(a);
    if (rc < 0) return -1;
    int verdict = 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        double x = r[2][at + i], lim = limit[i];
        verdict = clip_verdict(verdict, x, lim);
        tau[i] = r[3][at + i] = x > lim ? lim : x < -lim ? -lim : x;
    }
    if (verdict < 0) return 1;
    if (stop != Py_None) {
        PyObject *row = PySequence_GetItem(cmd_rows, k);
        PyObject *asked = row == NULL ? NULL : PyObject_CallFunction(stop, "nO", k, row);
        Py_XDECREF(row);
        int yes = asked == NULL ? -1 : PyObject_IsTrue(asked);
        Py_XDECREF(asked);
        if (yes != 0) return yes < 0 ? -1 : 2;
    }
    for (Py_ssize_t s = 0; s < steps; s++) {
        memcpy(ROW(p, RQ), q, bytes);
        memcpy(ROW(p, RV), v, bytes);
        if (step(p, h) < 0) return -1;
        int on = 0;
        for (Py_ssize_t i = 0; bounds != NULL && i < n; i++)
            if (q[i] >= bounds[n + i] || q[i] <= bounds[i]) on = 1; /* NaN bounds: free */
        if (!on) continue;
        PyObject *stop_args[3] = {p->rows[RQN], p->rows[RVN], s == steps - 1 ? Py_True : Py_False};
        PyObject *state = PyObject_Vectorcall(on_stop, stop_args, 3, NULL);
        if (state == NULL) return -1;
        static const char *const names[] = {"on_stop q", "on_stop v"};
        views held = {.count = 0};
        Py_buffer *b = NULL;
        if (!PyTuple_Check(state) || PyTuple_GET_SIZE(state) != 2)
            fail("plant_run", "on_stop", state, "expected a (q, v) tuple, received %R", state);
        else if ((b = take_vectors(&held, "plant_run", names, &PyTuple_GET_ITEM(state, 0), 2,
                                   NULL, n, 0u)) != NULL) {
            memmove(q, b[0].buf, bytes);
            memmove(v, b[1].buf, bytes);
        }
        release(&held);
        Py_DECREF(state);
        if (b == NULL) return -1;
    }
    return state_speed(p) < max_speed ? 0 : 3;
}

/* The closed loop (docs/performance.md#the-compiled-kernels); status as run_sample's. */
ENTRY(plant_run, E_PLANT_RUN, 15, "(plant, q, v, law, desired, record, limit, bounds, start, "
      "end, steps, h, max_speed, on_stop, stop)",
      " -> (k, status, speed): the closed loop of samples start to end - 1.") {
    static const char *const names[] = {"q", "v"};
    PlantObject *p = get_plant(fn, args[0]);
    if (p == NULL) return NULL;
    PyObject *law = args[3];
    PyObject *outer = PyTuple_Check(law) && PyTuple_GET_SIZE(law) == 4 ? PyTuple_GET_ITEM(law, 0)
                                                                       : NULL;
    int bank = outer != NULL && Py_IS_TYPE(outer, &BankType) && ((BankObject *)outer)->n == p->n;
    if (outer == NULL || !(bank || PyCallable_Check(outer)) ||
        !PyCallable_Check(PyTuple_GET_ITEM(law, 1)))
        return fail(fn, "law", law, "expected (outer or a Bank of the plant's joints, rnea, model, "
                    "data), received %R", law), NULL;
    for (int k = 4; k < 6; k++)
        if (!PyTuple_Check(args[k]) || PyTuple_GET_SIZE(args[k]) != k - 1)
            return fail(fn, k == 4 ? "desired" : "record", args[k], "expected a tuple of %d "
                        "arrays, received %R", k - 1, args[k]), NULL;
    int with_bounds = args[7] != Py_None;
    for (int k = 13; k < 15; k++)
        if (args[k] != Py_None && !PyCallable_Check(args[k]))
            return fail(fn, k == 13 ? "on_stop" : "stop", args[k], "expected a callable or None, "
                        "received %s", Py_TYPE(args[k])->tp_name), NULL;
    if (with_bounds && args[13] == Py_None)
        return fail(fn, "on_stop", args[13], "expected a callable with bounds"), NULL;
    Py_ssize_t n = p->n, start, end, steps, T = -1;
    double h, max_speed, *d[3], *r[4];
    Py_buffer *b = take_vectors(held, fn, names, args + 1, 2, NULL, n, 0u), *bounds = NULL;
    if (b == NULL) return NULL;
    for (int k = 0; k < 7 + with_bounds; k++) { /* desired's 3, record's 4, bounds */
        PyObject *obj = k < 7 ? PyTuple_GET_ITEM(args[k < 3 ? 4 : 5], k < 3 ? k : k - 3) : args[7];
        const char *arg = k < 3 ? "desired" : k < 7 ? "record" : "bounds";
        Py_buffer *a = take(held, fn, arg, obj, 2, k == 7 ? 2 : T, n, k >= 3 && k < 7);
        if (a == NULL) return NULL;
        if (T < 0) T = a->shape[0];
        if (k < 3) d[k] = DATA(*a);
        else if (k < 7) r[k - 3] = DATA(*a);
        else bounds = a;
    }
    Py_buffer *lim = take(held, fn, "limit", args[6], 1, n, 0, 0);
    if (lim == NULL) return NULL;
    const double *limit = DATA(*lim);
    Py_ssize_t bad = first_bad(limit, n, NON_NEGATIVE);
    if (bad >= 0)
        return fail_double(fn, "limit", limit[bad], "expected limits >= 0, received %R"), NULL;
    if (get_index(fn, "start", args[8], 0, T, &start) < 0 ||
        get_index(fn, "end", args[9], start, T, &end) < 0 ||
        get_index(fn, "steps", args[10], 1, PY_SSIZE_T_MAX, &steps) < 0 ||
        get_double(fn, "h", args[11], 1, &h) < 0 ||
        get_double(fn, "max_speed", args[12], 1, &max_speed) < 0)
        return NULL;
    memmove(ROW(p, RQN), DATA(b[0]), (size_t)n * sizeof(double)); /* q may be the row itself */
    memmove(ROW(p, RVN), DATA(b[1]), (size_t)n * sizeof(double));
    p->busy = 1;
    int status = 0;
    Py_ssize_t k = start;
    for (; k < end && status == 0; k++) {
        status = run_sample(p, &PyTuple_GET_ITEM(law, 0), d, r, PyTuple_GET_ITEM(args[5], 2),
                            limit, bounds != NULL ? DATA(*bounds) : NULL, k, steps, h,
                            max_speed, args[13], args[14]);
        if (status == 1) break; /* sample k is not kept */
    }
    p->busy = 0;
    return status < 0 ? NULL : Py_BuildValue("(nid)", k, status, state_speed(p));
}

static PyObject *py_calls(PyObject *Py_UNUSED(self), PyObject *Py_UNUSED(ignored)) {
    PyObject *d = PyDict_New();
    for (int k = 0; d != NULL && k < N_ENTRIES; k++) {
        PyObject *c = PyLong_FromUnsignedLongLong(ncalls[k]);
        if (c == NULL || PyDict_SetItemString(d, entry_names[k], c) < 0) Py_CLEAR(d);
        Py_XDECREF(c);
    }
    return d;
}

/* An adaptive law's estimator: parameters copied, the caller's theta and s (and q4, v4, a4)
 * held, the history of theta its own. Twins: control/payload_terms.py (named below). */
typedef struct {
    PyObject_HEAD
    Py_ssize_t n, nq, p, P, half, freeze, euclidean;
    int friction, stacked;
    double width, radius, dead_zone, leak_dt, boost, boost_decay; /* boost: theta[0]'s extra */
    Py_buffer theta, s, q4, v4, a4; /* held; q4, v4, a4 only when stacked */
    double *mem; /* lam, bound, kd, limit, zone (n); gains, theta0, lo, hi, gain_dt, g (P) */
    double *lam, *bound, *kd, *limit, *zone, *gains, *gain_dt, *theta0, *lo, *hi, *g;
    double *rows; /* samples x P */
    Py_ssize_t samples, capacity, saturated_samples;
} EstimatorObject;

static void estimator_dealloc(EstimatorObject *self) {
    Py_buffer *held[] = {&self->theta, &self->s, &self->q4, &self->v4, &self->a4};
    for (int k = 0; k < 5; k++) PyBuffer_Release(held[k]); /* a no-op when not held */
    PyMem_Free(self->mem);
    PyMem_Free(self->rows);
    PyObject_Free(self);
}

/* The adaptive laws' projected update (adapt_update_numpy) of theta, on g. */
static void adapt_core(EstimatorObject *est) {
    double *theta = DATA(est->theta), leak = est->leak_dt, radius = est->radius;
    const double *g = est->g, *gain = est->gain_dt, *theta0 = est->theta0, *lo = est->lo,
                 *hi = est->hi;
    for (Py_ssize_t i = 0; i < est->P; i++) {
        double rate = i == 0 ? gain[0] * (1.0 + est->boost) : gain[i];
        double x = theta[i] + (rate * g[i] - leak * (theta[i] - theta0[i]));
        theta[i] = x < lo[i] ? lo[i] : x > hi[i] ? hi[i] : x;
    }
    if (isfinite(radius)) {
        double norm = sqrt(theta[1] * theta[1] + theta[2] * theta[2] + theta[3] * theta[3]);
        double top = radius * (theta[0] > 0 ? theta[0] : 0.0);
        if (norm > top) {
            double scale = top / norm;
            for (int k = 1; k < 4; k++) theta[k] *= scale;
        }
    }
}

/* Record the estimate this sample used, then the update unless frozen (clipped with freeze, or
 * s's below the dead zone's square): True; False (nothing recorded) when total is not finite. */
static PyObject *estimator_record(EstimatorObject *e, double total, double ss, int clipped) {
    if (!isfinite(total)) Py_RETURN_FALSE;
    if (e->samples == e->capacity) {
        Py_ssize_t cap = e->capacity < 1024 ? 1024 : 2 * e->capacity;
        if (cap > PY_SSIZE_T_MAX / 8 / e->P) return PyErr_NoMemory();
        double *rows = PyMem_Realloc(e->rows, (size_t)(cap * e->P) * sizeof(double));
        if (rows == NULL) return PyErr_NoMemory();
        e->rows = rows;
        e->capacity = cap;
    }
    memcpy(e->rows + e->samples * e->P, DATA(e->theta), (size_t)e->P * sizeof(double));
    e->samples++;
    if (e->freeze && clipped > 0) e->saturated_samples++;
    else if (e->dead_zone == 0.0 || ss >= e->dead_zone * e->dead_zone) adapt_core(e);
    e->boost *= e->boost_decay;
    Py_RETURN_TRUE;
}

/* Column k of the regressor at joint i: y's, or 2 (copies 1 + k and half + 1 + k) of the stacked
 * RNEA result y (slotine_torque_numpy). Y's column k > 0 is this less column 0. */
static inline double column(const EstimatorObject *est, int stacked, const double *y,
                            Py_ssize_t k, Py_ssize_t i) {
    Py_ssize_t n = est->n;
    if (!stacked) return y[k * n + i];
    return 2.0 * (y[(1 + k) * n + i] + y[(est->half + 1 + k) * n + i]);
}

/* tau += Y theta, g = U's (U = Y when u is NULL, else the columns u, laid out as y), plus the
 * friction terms at w (s shrunk by zone), then recorded. sfc-adaptive (payload_step_numpy): s =
 * clip(lam e + w - v, +-bound); ctc-adaptive (stacked, slotine_torque_numpy): y = tau the
 * stacked RNEA result. The arrays may alias. */
static inline Py_ALWAYS_INLINE PyObject *estimate(EstimatorObject *est, int stacked, double *tau,
                                                  const double *y, const double *u,
                                                  const double *e, const double *v,
                                                  const double *w) {
    Py_ssize_t n = est->n, p = est->p, half = est->half;
    int clipped = 0;
    double width = est->width, *g = est->g, *s = DATA(est->s), ss = 0.0, total = 0.0;
    const double *lam = est->lam, *bound = est->bound, *limit = est->limit, *zone = est->zone,
                 *theta = DATA(est->theta);
    for (Py_ssize_t k = 0; k < p; k++) g[k] = 0.0;
    for (Py_ssize_t i = 0; i < n; i++) {
        double si = s[i], t = stacked ? 2.0 * tau[i] - y[half * n + i] : tau[i];
        if (!stacked) {
            double raw = lam[i] * e[i] + (w[i] - v[i]);
            si = raw > bound[i] ? bound[i] : raw < -bound[i] ? -bound[i] : raw;
        }
        double y0 = column(est, stacked, y, 0, i);
        double u0 = u != NULL ? column(est, stacked, u, 0, i) : y0;
        for (Py_ssize_t k = 0; k < p; k++) {
            double yk = k == 0 ? y0 : column(est, stacked, y, k, i) - y0;
            double uk = u == NULL ? yk : k == 0 ? u0 : column(est, stacked, u, k, i) - u0;
            t += theta[k] * yk;
            g[k] += uk * si;
        }
        if (est->friction) {
            double sign = tanh(w[i] / width);
            double shrunk = si > zone[i] ? si - zone[i] : si < -zone[i] ? si + zone[i] : 0.0 * si;
            g[p + i] = w[i] * shrunk;
            g[p + n + i] = sign * shrunk;
            t += theta[p + i] * w[i] + theta[p + n + i] * sign;
        }
        ss += si * si;
        clipped = clip_verdict(clipped, t, limit[i]);
        if (!stacked) s[i] = si;
        tau[i] = t;
    }
    for (Py_ssize_t k = 0; k < est->P; k++) total += g[k];
    return estimator_record(est, total, ss, clipped);
}

/* ctc-adaptive's stacked RNEA inputs (slotine_inputs_numpy) into q4, v4, a4 and s. */
static void inputs_core(const EstimatorObject *est, const double *q, const double *d,
                        const double *v, const double *vd, const double *ad) {
    const double sqrt2 = 1.4142135623730951;
    Py_ssize_t n = est->n, nq = est->nq, half = est->half;
    int euclidean = est->euclidean;
    const double *lam = est->lam, *kd = est->kd;
    double *s = DATA(est->s), *q4 = DATA(est->q4), *v4 = DATA(est->v4), *a4 = DATA(est->a4);
    for (Py_ssize_t i = 0; i < n; i++) {
        double e = euclidean ? d[i] - q[i] : d[i], rate = vd[i] - v[i];
        double vr = vd[i] + lam[i] * e, si = lam[i] * e + rate, ar = ad[i] + lam[i] * rate;
        double x1 = v[i] + 0.125 * vr, x2 = sqrt2 * (v[i] - 0.125 * vr);
        s[i] = si;
        for (Py_ssize_t k = 0; k < half; k++) {
            v4[k * n + i] = x1;
            v4[(half + k) * n + i] = x2;
            a4[k * n + i] = k == 0 ? 0.5 * (ar + kd[i] * si) : 0.5 * ar;
            a4[(half + k) * n + i] = 0.0;
        }
    }
    for (Py_ssize_t k = 0; k < 2 * half; k++) memmove(q4 + k * nq, q, (size_t)nq * sizeof(double));
}

/* SettingsError unless the estimator was built for ctc-adaptive's step (stacked) or not. */
static int check_kind(const char *fn, const EstimatorObject *e, int stacked) {
    if (e->stacked == stacked) return 0;
    return fail(fn, "self", NULL, "expected an estimator built for this step, received %s",
                e->stacked ? "ctc-adaptive's" : "sfc-adaptive's");
}

METHOD(sfc_step, E_ESTIMATOR_STEP, 5, "(tau, y, e, v, v_d)",
       " -> bool: payload_step_numpy's terms with the handle's parameters, then the recorded, "
       "projected update (False: not finite, nothing recorded).") {
    static const char *const names[] = {"tau", "y", "e", "v", "v_d"};
    Py_ssize_t n = self->n, sizes[5] = {n, self->p * n, n, n, n};
    if (check_kind(fn, self, 0) < 0) return NULL;
    Py_buffer *b = take_vectors(held, fn, names, args, 5, sizes, 0, 1u);
    if (b == NULL) return NULL;
    return estimate(self, 0, DATA(b[0]), DATA(b[1]), NULL, DATA(b[2]), DATA(b[3]), DATA(b[4]));
}

METHOD(sfc_step_split, E_ESTIMATOR_STEP, 6, "(tau, y, u, e, v, v_d)",
       " -> bool: sfc_step's, the torque from the columns y and the update from the columns u "
       "(the same layout), then the recorded, projected update.") {
    static const char *const names[] = {"tau", "y", "u", "e", "v", "v_d"};
    Py_ssize_t n = self->n, sizes[6] = {n, self->p * n, self->p * n, n, n, n};
    if (check_kind(fn, self, 0) < 0) return NULL;
    Py_buffer *b = take_vectors(held, fn, names, args, 6, sizes, 0, 1u);
    if (b == NULL) return NULL;
    return estimate(self, 0, DATA(b[0]), DATA(b[1]), DATA(b[2]), DATA(b[3]), DATA(b[4]),
                    DATA(b[5]));
}

METHOD(ctc_inputs, E_ESTIMATOR_INPUTS, 5, "(q, d, v, v_d, a_d)",
       ": slotine_inputs_numpy's into the held q4, v4, a4 and s.") {
    static const char *const names[] = {"q", "d", "v", "v_d", "a_d"};
    Py_ssize_t n = self->n, sizes[5] = {self->nq, n, n, n, n};
    if (check_kind(fn, self, 1) < 0) return NULL;
    Py_buffer *b = take_vectors(held, fn, names, args, 5, sizes, 0, 0u);
    if (b == NULL) return NULL;
    inputs_core(self, DATA(b[0]), DATA(b[1]), DATA(b[2]), DATA(b[3]), DATA(b[4]));
    Py_RETURN_NONE;
}

METHOD(ctc_torque, E_ESTIMATOR_STEP, 2, "(r, v_d)",
       " -> bool: slotine_torque_numpy's terms into r[:n], then the update.") {
    static const char *const names[] = {"r", "v_d"};
    Py_ssize_t sizes[2] = {2 * self->half * self->n, self->n};
    if (check_kind(fn, self, 1) < 0) return NULL;
    Py_buffer *b = take_vectors(held, fn, names, args, 2, sizes, 0, 1u);
    if (b == NULL) return NULL;
    return estimate(self, 1, DATA(b[0]), DATA(b[0]), NULL, NULL, NULL, DATA(b[1]));
}

METHOD(reset, E_UNCOUNTED, 4, "(dt, leak_dt, boost, decay)",
       ": gains times dt, theta = theta0, history cleared; theta[0]'s gain times 1 + boost, "
       "boost times decay after each sample.") {
    double dt, leak, boost, decay;
    if (get_double(fn, "dt", args[0], 1, &dt) < 0 ||
        get_double(fn, "leak_dt", args[1], 0, &leak) < 0 ||
        get_double(fn, "boost", args[2], 0, &boost) < 0 ||
        get_double(fn, "decay", args[3], 0, &decay) < 0)
        return NULL;
    if (decay > 1.0)
        return fail_double(fn, "decay", decay, "expected decay <= 1.0, received %R"), NULL;
    for (Py_ssize_t k = 0; k < self->P; k++)
        if (!isfinite(self->gains[k] * dt))
            return fail_double(fn, "dt", dt, "expected gains times dt finite, received dt %R"),
                   NULL;
    for (Py_ssize_t k = 0; k < self->P; k++) self->gain_dt[k] = self->gains[k] * dt;
    memcpy(DATA(self->theta), self->theta0, (size_t)self->P * sizeof(double));
    self->leak_dt = leak;
    self->boost = boost;
    self->boost_decay = decay;
    self->samples = self->saturated_samples = 0;
    Py_RETURN_NONE;
}

static PyObject *estimator_history(EstimatorObject *self, PyObject *Py_UNUSED(ignored)) {
    return PyBytes_FromStringAndSize((const char *)self->rows,
                                     (Py_ssize_t)sizeof(double) * self->samples * self->P);
}

static PyMethodDef estimator_methods[] = {
    DEF(estimator_, sfc_step), DEF(estimator_, sfc_step_split), DEF(estimator_, ctc_inputs),
    DEF(estimator_, ctc_torque),
    DEF(estimator_, reset),
    {"history", (PyCFunction)estimator_history, METH_NOARGS,
     "history() -> bytes: samples x P float64, the estimate each sample used."},
    {NULL, NULL, 0, NULL},
};

static PyMemberDef estimator_members[] = {
    SIZE_MEMBER(EstimatorObject, n, "Number of joints."),
    {"size", T_PYSSIZET, offsetof(EstimatorObject, P), READONLY, "Estimated parameters P."},
    SIZE_MEMBER(EstimatorObject, samples, "Samples recorded since the last reset."),
    SIZE_MEMBER(EstimatorObject, saturated_samples,
                "Samples whose update was skipped for a clipped torque since the last reset."),
    {NULL, 0, 0, 0, NULL},
};

HANDLE_TYPE(Estimator, estimator, 0, "An adaptive law's estimator (built by estimator_new).",
            .tp_methods = estimator_methods, .tp_members = estimator_members);

/* Fill the zeroed handle e from estimator_new's arguments; -1 with an error set. */
static int estimator_init(EstimatorObject *e, const char *fn, PyObject *const *args, views *held) {
    static const char *const names[] = {"lam", "bound", "kd", "limit", "zone", "gains", "theta0",
                                        "lo", "hi"};
    static const int want[] = {FINITE, NON_NEGATIVE, FINITE, NON_NEGATIVE, NON_NEGATIVE,
                               FINITE | NON_NEGATIVE, 0, 0, 0};
    static const char *const rule[] = {"", "expected finite gains, received %R",
                                       "expected values >= 0 (inf allowed), received %R",
                                       "expected finite gains >= 0, received %R"};
    if (get_index(fn, "p", args[11], 1, 10, &e->p) < 0 ||
        get_double(fn, "width", args[12], 1, &e->width) < 0 ||
        get_input(fn, "radius", args[13], &e->radius) < 0 ||
        get_double(fn, "dead_zone", args[14], 0, &e->dead_zone) < 0 ||
        get_index(fn, "freeze", args[15], 0, 1, &e->freeze) < 0 ||
        get_index(fn, "euclidean", args[16], 0, 1, &e->euclidean) < 0)
        return -1;
    if (!(e->radius >= 0))
        return fail(fn, "radius", args[13], "expected a number >= 0, received %R", args[13]);
    if (get_array(fn, "s", args[1], 1, -1, 0, 1, &e->s) < 0) return -1;
    Py_ssize_t p = e->p, n = e->n = e->s.shape[0], P;
    if (n < 1 || n > MAX_JOINTS)
        return fail(fn, "s", NULL, "expected 1 to %d joints, received %zd", MAX_JOINTS, n);
    if (get_array(fn, "theta", args[0], 1, -1, 0, 1, &e->theta) < 0) return -1;
    P = e->P = e->theta.shape[0];
    if (P != p && P != p + 2 * n) {
        PyObject *shape = Py_BuildValue("(n)", P);
        return fail_new(fn, "theta", shape, "expected shape (%zd,), received shape %R", p + 2 * n,
                        shape);
    }
    if (isfinite(e->radius) && P < 4)
        return fail(fn, "radius", args[13], "expected inf for a theta of %zd values, received %R",
                    P, args[13]);
    const Py_ssize_t sizes[9] = {n, n, n, n, n, P, P, P, P};
    Py_buffer *b = take_vectors(held, fn, names, args + 2, 9, sizes, 0, 0u);
    if (b == NULL) return -1;
    for (int k = 0; k < 9; k++) {
        Py_ssize_t bad = first_bad(DATA(b[k]), sizes[k], want[k]);
        if (bad >= 0) return fail_double(fn, names[k], DATA(b[k])[bad], rule[want[k]]);
    }
    for (Py_ssize_t i = 0; i < P; i++)
        if (!(DATA(b[7])[i] <= DATA(b[8])[i]))
            return fail_double(fn, "lo", DATA(b[7])[i], "expected bounds lo <= hi, received %R");
    if ((e->mem = PyMem_Calloc((size_t)(5 * n + 6 * P), sizeof(double))) == NULL)
        return PyErr_NoMemory(), -1;
    double **vecs[9] = {&e->lam, &e->bound, &e->kd, &e->limit, &e->zone, &e->gains, &e->theta0,
                        &e->lo, &e->hi}, *next = e->mem;
    for (int k = 0; k < 9; next += sizes[k++]) *vecs[k] = memcpy(next, b[k].buf, (size_t)b[k].len);
    e->gain_dt = next;
    e->g = next + P;
    e->half = p + 1;
    e->friction = P == p + 2 * n;
    int none = (args[17] == Py_None) + (args[18] == Py_None) + (args[19] == Py_None);
    if (none != 0 && none != 3)
        return fail(fn, "q4", NULL, "expected q4, v4 and a4 all arrays or all None");
    if (none == 3) return 0;
    Py_ssize_t copies = 2 * e->half;
    if (get_array(fn, "v4", args[18], 1, copies * n, 0, 1, &e->v4) < 0 ||
        get_array(fn, "a4", args[19], 1, copies * n, 0, 1, &e->a4) < 0 ||
        get_array(fn, "q4", args[17], 1, -1, 0, 1, &e->q4) < 0)
        return -1;
    Py_ssize_t size = e->q4.shape[0];
    e->stacked = 1;
    e->nq = size / copies;
    if (size % copies != 0 || e->nq < 1 || (e->euclidean && e->nq != n))
        return fail(fn, "q4", NULL, "expected a multiple of %zd values (%zd when euclidean), "
                    "received %zd", copies, copies * n, size);
    return 0;
}

/* theta (P,), P = p or p + 2 n, s (n,) held; q4, v4, a4 all None (sfc-adaptive) or
 * of 2 (p + 1) times nq, n, n values (ctc-adaptive); radius inf: no bound on the moments. */
ENTRY(estimator_new, E_ESTIMATOR_NEW, 20, "(theta, s, lam, bound, kd, limit, zone, gains, "
      "theta0, lo, hi, p, width, radius, dead_zone, freeze, euclidean, q4, v4, a4)",
      " -> Estimator.") {
    EstimatorObject *e = (EstimatorObject *)PyType_GenericAlloc(&EstimatorType, 0); /* zeroed */
    if (e != NULL && estimator_init(e, fn, args, held) < 0) Py_CLEAR(e);
    return (PyObject *)e;
}

static PyMethodDef methods[] = {
    DEF(py_, bank_new), DEF(py_, bank_eval), DEF(py_, phi), DEF(py_, sfc_accel),
    DEF(py_, pd_accel), DEF(py_, plant_new), DEF(py_, plant_step), DEF(py_, plant_reset),
    DEF(py_, plant_run), DEF(py_, clip), DEF(py_, estimator_new),
    {"calls", (PyCFunction)py_calls, METH_NOARGS,
     "calls() -> dict: completed calls of each entry point since import."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, .m_name = "_kernels", .m_size = -1, .m_methods = methods,
    .m_doc = "Compiled hot path of sfc_pin (fuzzy bank, tracking laws, plant step and closed "
             "loop, clip, payload step).",
};

PyMODINIT_FUNC PyInit__kernels(void) {
    PyObject *errors = PyImport_ImportModule("sfc_pin.errors");
    if (errors == NULL) return NULL;
    SettingsError = PyObject_GetAttrString(errors, "SettingsError");
    Py_DECREF(errors);
    PyObject *m = SettingsError == NULL ? NULL : PyModule_Create(&module);
    if (m == NULL) return NULL;
    if (PyModule_AddIntConstant(m, "MAX_JOINTS", MAX_JOINTS) < 0 ||
        PyModule_AddIntConstant(m, "MAX_ITERATIONS", MAX_ITERATIONS) < 0 ||
        PyModule_AddType(m, &BankType) < 0 || PyModule_AddType(m, &PlantType) < 0 ||
        PyModule_AddType(m, &EstimatorType) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
