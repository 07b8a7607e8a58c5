/*
 * Hot-path kernels of sfc_pin: the fuzzy bank (paper eq. 8 as bilinear interpolation), the
 * outer-loop accelerations of the tracking laws, and the vector arithmetic of the plant's
 * RK4 step and dry-friction impulse. Each replaces a handful of NumPy operations on short
 * vectors, whose per-call overhead dominates at robot sizes. The NumPy code in bank.py,
 * control.py and plant.py is the reference these kernels are tested against.
 *
 * All arrays are C-contiguous float64 buffers. Units are those of the callers: [rad],
 * [rad/s], [rad/s^2], [N m], [s].
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

typedef struct {
    Py_buffer view;
    double *data;
    Py_ssize_t n;
} vec;

static int get_vec(PyObject *obj, vec *v, int writable, const char *name) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, &v->view, flags) < 0) {
        PyErr_Format(PyExc_TypeError, "%s: expected a C-contiguous float64 array%s", name,
                     writable ? " (writable)" : "");
        return -1;
    }
    const char *f = v->view.format;
    if (v->view.itemsize != 8 || f == NULL ||
        !(strcmp(f, "d") == 0 || strcmp(f, "<d") == 0 || strcmp(f, "=d") == 0)) {
        PyBuffer_Release(&v->view);
        PyErr_Format(PyExc_TypeError, "%s: expected float64 values", name);
        return -1;
    }
    v->data = (double *)v->view.buf;
    v->n = v->view.len / 8;
    return 0;
}

static void release(vec *vs, int count) {
    for (int i = 0; i < count; i++) PyBuffer_Release(&vs[i].view);
}

/* Parse `count` buffers from args; `writable` is a bit mask over their positions. */
static int get_vecs(PyObject *const *args, vec *vs, int count, unsigned writable,
                    const char *const *names) {
    for (int i = 0; i < count; i++) {
        if (get_vec(args[i], &vs[i], (writable >> i) & 1u, names[i]) < 0) {
            release(vs, i);
            return -1;
        }
    }
    return 0;
}

static int check_len(vec *vs, int count, Py_ssize_t n, const char *const *names) {
    for (int i = 0; i < count; i++) {
        if (vs[i].n < n) {
            PyErr_Format(PyExc_ValueError, "%s: expected at least %zd values, got %zd",
                         names[i], n, vs[i].n);
            return -1;
        }
    }
    return 0;
}

/* ------------------------------------------------------------------ fuzzy inference */

/* Cell index i and weight w of x on increasing nodes[0..m-1], clamped to the outer nodes. */
static inline void cell(const double *nodes, Py_ssize_t m, double x, Py_ssize_t *i,
                        double *w) {
    if (x <= nodes[0]) { *i = 0; *w = 0.0; return; }
    if (x >= nodes[m - 1]) { *i = m - 2; *w = 1.0; return; }
    Py_ssize_t k = 0;
    while (k < m - 2 && x >= nodes[k + 1]) k++;
    *i = k;
    *w = (x - nodes[k]) / (nodes[k + 1] - nodes[k]);
}

/*
 * Packed bank: [n, then per joint: N1, N2, nodes_e[N1], nodes_r[N2], table[N1*N2]]
 * (table row-major: rows for the error sets, columns for the rate sets).
 * Evaluates phi_j(e_j, de_j) into out (eq. 8: bilinear on the grid, constant beyond it).
 */
static int bank_eval(const vec *params, const double *e, const double *de, double *out,
                     Py_ssize_t n) {
    const double *p = params->data;
    const double *end = p + params->n;
    if (params->n < 1 || (Py_ssize_t)p[0] != n) {
        PyErr_Format(PyExc_ValueError, "bank parameters are for %zd joints, inputs for %zd",
                     params->n < 1 ? (Py_ssize_t)-1 : (Py_ssize_t)p[0], n);
        return -1;
    }
    p++;
    for (Py_ssize_t j = 0; j < n; j++) {
        if (p + 2 > end) goto malformed;
        Py_ssize_t n1 = (Py_ssize_t)p[0], n2 = (Py_ssize_t)p[1];
        const double *ne = p + 2, *nr = ne + n1, *t = nr + n2;
        if (n1 < 2 || n2 < 2 || t + n1 * n2 > end) goto malformed;
        double x = e[j], y = de[j];
        if (isnan(x) || isnan(y)) {
            out[j] = NAN;
        } else {
            Py_ssize_t a, b;
            double w, u;
            cell(ne, n1, x, &a, &w);
            cell(nr, n2, y, &b, &u);
            const double *r0 = t + a * n2, *r1 = r0 + n2;
            out[j] = (1.0 - w) * ((1.0 - u) * r0[b] + u * r0[b + 1]) +
                     w * ((1.0 - u) * r1[b] + u * r1[b + 1]);
        }
        p = t + n1 * n2;
    }
    return 0;
malformed:
    PyErr_SetString(PyExc_ValueError, "malformed bank parameters");
    return -1;
}

/* bank_eval(params, e, de, out) -> out */
static PyObject *py_bank_eval(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs) {
    static const char *const names[] = {"params", "e", "de", "out"};
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "bank_eval(params, e, de, out)");
        return NULL;
    }
    vec v[4];
    if (get_vecs(args, v, 4, 1u << 3, names) < 0) return NULL;
    Py_ssize_t n = v[3].n;
    int rc = check_len(v + 1, 2, n, names + 1);
    if (rc == 0) rc = bank_eval(&v[0], v[1].data, v[2].data, v[3].data, n);
    release(v, 4);
    if (rc < 0) return NULL;
    Py_INCREF(args[3]);
    return args[3];
}

/* phi(params, e, de) -> float: the first joint of a packed bank at scalar inputs */
static PyObject *py_phi(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs) {
    static const char *const names[] = {"params"};
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "phi(params, e, de)");
        return NULL;
    }
    double e = PyFloat_AsDouble(args[1]), de = PyFloat_AsDouble(args[2]), out = 0.0;
    if (PyErr_Occurred()) return NULL;
    vec v;
    if (get_vecs(args, &v, 1, 0, names) < 0) return NULL;
    int rc = bank_eval(&v, &e, &de, &out, 1);
    release(&v, 1);
    if (rc < 0) return NULL;
    return PyFloat_FromDouble(out);
}

/* sfc_accel(params, out, e, v, v_d, a_d) -> out = a_d + Phi(e, v_d - v) */
static PyObject *py_sfc_accel(PyObject *Py_UNUSED(self), PyObject *const *args,
                              Py_ssize_t nargs) {
    static const char *const names[] = {"params", "out", "e", "v", "v_d", "a_d"};
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError, "sfc_accel(params, out, e, v, v_d, a_d)");
        return NULL;
    }
    vec b[6];
    if (get_vecs(args, b, 6, 1u << 1, names) < 0) return NULL;
    Py_ssize_t n = b[1].n;
    int rc = check_len(b + 2, 4, n, names + 2);
    if (rc == 0) {
        double *out = b[1].data, de[64];
        const double *v = b[3].data, *vd = b[4].data;
        double *rate = n <= 64 ? de : (double *)PyMem_Malloc(sizeof(double) * n);
        if (rate == NULL) {
            PyErr_NoMemory();
            rc = -1;
        } else {
            for (Py_ssize_t i = 0; i < n; i++) rate[i] = vd[i] - v[i];
            rc = bank_eval(&b[0], b[2].data, rate, out, n);
            if (rc == 0)
                for (Py_ssize_t i = 0; i < n; i++) out[i] += b[5].data[i];
            if (rate != de) PyMem_Free(rate);
        }
    }
    release(b, 6);
    if (rc < 0) return NULL;
    Py_INCREF(args[1]);
    return args[1];
}

/* pd_accel(kp, kv, out, e, v, v_d, a_d) -> out = a_d + kp e + kv (v_d - v) */
static PyObject *py_pd_accel(PyObject *Py_UNUSED(self), PyObject *const *args,
                             Py_ssize_t nargs) {
    static const char *const names[] = {"kp", "kv", "out", "e", "v", "v_d", "a_d"};
    if (nargs != 7) {
        PyErr_SetString(PyExc_TypeError, "pd_accel(kp, kv, out, e, v, v_d, a_d)");
        return NULL;
    }
    vec b[7];
    if (get_vecs(args, b, 7, 1u << 2, names) < 0) return NULL;
    Py_ssize_t n = b[2].n;
    int rc = check_len(b, 7, n, names);
    if (rc == 0) {
        const double *kp = b[0].data, *kv = b[1].data, *e = b[3].data, *v = b[4].data,
                     *vd = b[5].data, *ad = b[6].data;
        for (Py_ssize_t i = 0; i < n; i++)
            b[2].data[i] = ad[i] + kp[i] * e[i] + kv[i] * (vd[i] - v[i]);
    }
    release(b, 7);
    if (rc < 0) return NULL;
    Py_INCREF(args[2]);
    return args[2];
}

/* ------------------------------------------------------------------------ RK4 step */

/*
 * The plant's workspace W is a (ROWS, n) array; rows (plant.py mirrors this layout):
 * 0 q, 1 v, 2 tau (the constant torque of the stages), 3 fv, 4-6 q2 v2 t2, 7-9 q3 v3 t3,
 * 10-12 q4 v4 t4, 13-16 a1..a4, 17 dq, 18 q_new, 19 v_new, 20 t1, 21 the applied torque.
 */
enum { RQ, RV, RTAU, RFV, RQ2, RV2, RT2, RQ3, RV3, RT3, RQ4, RV4, RT4,
       RA1, RA2, RA3, RA4, RDQ, RQN, RVN, RT1, RTAU0, ROWS };

static int workspace(PyObject *obj, vec *w, Py_ssize_t *n) {
    if (get_vec(obj, w, 1, "W") < 0) return -1;
    if (w->view.ndim != 2 || w->view.shape[0] != ROWS) {
        PyBuffer_Release(&w->view);
        PyErr_Format(PyExc_ValueError, "W: expected a (%d, n) workspace", ROWS);
        return -1;
    }
    *n = w->view.shape[1];
    return 0;
}

#define ROW(W, r, n) ((W) + (Py_ssize_t)(r) * (n))

/* Stribeck bounds of the dry friction against + and - motion at speed v. */
static inline void stribeck(double v, double fc, double fsp, double fsn, double vs,
                            double *pos, double *neg) {
    double r = v / vs, decay = exp(-r * r);
    *pos = fc + (fsp - fc) * decay;
    *neg = fc + (fsn - fc) * decay;
}


/*
 * rk4_begin(W, q, v, tau[, fc, fs_pos, fs_neg, vs]) -> bool: copy the state and torque in,
 * t1 = tau - fv v. With the friction arguments, and every joint moving (v != 0), the
 * stages' torque becomes tau - f_slide(v) (Stribeck bound at the start velocity, against the
 * motion) and the result is True (a sliding step); otherwise False.
 */
static PyObject *py_rk4_begin(PyObject *Py_UNUSED(self), PyObject *const *args,
                              Py_ssize_t nargs) {
    static const char *const names[] = {"q", "v", "tau", "fc", "fs_pos", "fs_neg"};
    if (nargs != 4 && nargs != 8) {
        PyErr_SetString(PyExc_TypeError, "rk4_begin(W, q, v, tau[, fc, fs_pos, fs_neg, vs])");
        return NULL;
    }
    int count = nargs == 8 ? 6 : 3;
    double vs = nargs == 8 ? PyFloat_AsDouble(args[7]) : 1.0;
    if (PyErr_Occurred()) return NULL;
    vec w, b[6];
    Py_ssize_t n;
    if (workspace(args[0], &w, &n) < 0) return NULL;
    if (get_vecs(args + 1, b, count, 0, names) < 0) { release(&w, 1); return NULL; }
    int rc = check_len(b, count, n, names), sliding = 0;
    if (rc == 0) {
        double *W = w.data;
        const double *v = b[1].data, *fv = ROW(W, RFV, n);
        double *tau = ROW(W, RTAU, n), *t1 = ROW(W, RT1, n);
        memcpy(ROW(W, RQ, n), b[0].data, sizeof(double) * n);
        memcpy(ROW(W, RV, n), v, sizeof(double) * n);
        memcpy(tau, b[2].data, sizeof(double) * n);
        memcpy(ROW(W, RTAU0, n), b[2].data, sizeof(double) * n);
        if (count == 6) {
            sliding = 1;
            for (Py_ssize_t i = 0; i < n; i++)
                if (v[i] == 0.0) sliding = 0;
        }
        for (Py_ssize_t i = 0; i < n; i++) {
            if (sliding) {
                double pos, neg;
                stribeck(v[i], b[3].data[i], b[4].data[i], b[5].data[i], vs, &pos, &neg);
                tau[i] -= v[i] > 0 ? pos : -neg;
            }
            t1[i] = tau[i] - fv[i] * v[i];
        }
    }
    release(b, count);
    release(&w, 1);
    if (rc < 0) return NULL;
    return PyBool_FromLong(sliding);
}

/*
 * rk4_stage(W, a, stage, h): store the acceleration of stage s (1..3) and form the inputs of
 * stage s + 1: q_{s+1} = q + c v_s, v_{s+1} = v + c a_s, t_{s+1} = tau - fv v_{s+1}, with
 * c = h/2 for s = 1, 2 and c = h for s = 3 (v_1 = v).
 */
static PyObject *py_rk4_stage(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs) {
    static const char *const names[] = {"a"};
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "rk4_stage(W, a, stage, h)");
        return NULL;
    }
    long s = PyLong_AsLong(args[2]);
    double h = PyFloat_AsDouble(args[3]);
    if (PyErr_Occurred()) return NULL;
    if (s < 1 || s > 3) {
        PyErr_SetString(PyExc_ValueError, "stage: expected 1, 2 or 3");
        return NULL;
    }
    vec w, a;
    Py_ssize_t n;
    if (workspace(args[0], &w, &n) < 0) return NULL;
    if (get_vecs(args + 1, &a, 1, 0, names) < 0) { release(&w, 1); return NULL; }
    int rc = check_len(&a, 1, n, names);
    if (rc == 0) {
        double *W = w.data;
        static const int vrow[] = {0, RV, RV2, RV3};
        double c = s == 3 ? h : 0.5 * h;
        double *as = ROW(W, RA1 + (s - 1), n);
        const double *q = ROW(W, RQ, n), *v = ROW(W, RV, n), *vs = ROW(W, vrow[s], n);
        const double *tau = ROW(W, RTAU, n), *fv = ROW(W, RFV, n);
        double *qn = ROW(W, RQ2 + 3 * (s - 1), n), *vn = qn + n, *tn = vn + n;
        memcpy(as, a.data, sizeof(double) * n);
        for (Py_ssize_t i = 0; i < n; i++) {
            qn[i] = q[i] + c * vs[i];
            vn[i] = v[i] + c * as[i];
            tn[i] = tau[i] - fv[i] * vn[i];
        }
    }
    release(&a, 1);
    release(&w, 1);
    if (rc < 0) return NULL;
    Py_RETURN_NONE;
}

/*
 * rk4_end(W, a4, h) -> (max |v_new|, kept): v_new = v + h/6 (a1 + 2 a2 + 2 a3 + a4),
 * dq = h/6 (v + 2 v2 + 2 v3 + v4), q_new = q + dq. The speed is inf when a value is not
 * finite; kept tells whether every joint's velocity kept the sign it started with.
 */
static PyObject *py_rk4_end(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs) {
    static const char *const names[] = {"a4"};
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "rk4_end(W, a4, h)");
        return NULL;
    }
    double h = PyFloat_AsDouble(args[2]);
    if (PyErr_Occurred()) return NULL;
    vec w, a;
    Py_ssize_t n;
    if (workspace(args[0], &w, &n) < 0) return NULL;
    if (get_vecs(args + 1, &a, 1, 0, names) < 0) { release(&w, 1); return NULL; }
    int rc = check_len(&a, 1, n, names), kept = 1;
    double top = 0.0;
    if (rc == 0) {
        double *W = w.data, k = h / 6.0;
        memcpy(ROW(W, RA4, n), a.data, sizeof(double) * n);
        const double *q = ROW(W, RQ, n), *v = ROW(W, RV, n), *v2 = ROW(W, RV2, n),
                     *v3 = ROW(W, RV3, n), *v4 = ROW(W, RV4, n), *a1 = ROW(W, RA1, n),
                     *a2 = ROW(W, RA2, n), *a3 = ROW(W, RA3, n), *a4 = ROW(W, RA4, n);
        double *dq = ROW(W, RDQ, n), *qn = ROW(W, RQN, n), *vn = ROW(W, RVN, n);
        for (Py_ssize_t i = 0; i < n; i++) {
            vn[i] = v[i] + k * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
            dq[i] = k * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            qn[i] = q[i] + dq[i];
            double m = fabs(vn[i]);
            if (!isfinite(m) || !isfinite(qn[i])) top = INFINITY;
            else if (m > top) top = m;
            if (!(vn[i] * v[i] > 0)) kept = 0;
        }
    }
    release(&a, 1);
    release(&w, 1);
    if (rc < 0) return NULL;
    return Py_BuildValue("(dO)", top, kept ? Py_True : Py_False);
}

/*
 * dry_friction(W, minv, h, fc, fs_pos, fs_neg, vs, iterations, tol) -> number of stuck joints.
 * Applies the dry-friction impulse of a step to v_new, dq, q_new in place: per joint a
 * friction f in [-fs_neg', fs_pos'] (Stribeck bounds at the start velocity) that stops the
 * joint if it can (stick), else the bound (slip); coupled joints by projected Gauss-Seidel
 * on h M^-1. A sticking joint ends exactly at rest, having moved h/2 v over the step.
 */
static PyObject *py_dry_friction(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs) {
    static const char *const names[] = {"minv", "fc", "fs_pos", "fs_neg"};
    if (nargs != 9) {
        PyErr_SetString(PyExc_TypeError,
                        "dry_friction(W, minv, h, fc, fs_pos, fs_neg, vs, iterations, tol)");
        return NULL;
    }
    double h = PyFloat_AsDouble(args[2]);
    double vs = PyFloat_AsDouble(args[6]);
    long iters = PyLong_AsLong(args[7]);
    double tol = PyFloat_AsDouble(args[8]);
    if (PyErr_Occurred()) return NULL;
    vec w, b[4];
    Py_ssize_t n;
    if (workspace(args[0], &w, &n) < 0) return NULL;
    PyObject *bufs[4] = {args[1], args[3], args[4], args[5]};
    if (get_vecs(bufs, b, 4, 0, names) < 0) { release(&w, 1); return NULL; }
    int rc = 0;
    long stuck_count = 0;
    if (b[0].n < n * n || check_len(b + 1, 3, n, names + 1) < 0) {
        if (!PyErr_Occurred())
            PyErr_Format(PyExc_ValueError, "minv: expected %zd values", n * n);
        rc = -1;
    }
    double *buf = NULL;
    if (rc == 0) {
        buf = (double *)PyMem_Malloc(sizeof(double) * 5 * (size_t)n + 1);
        if (buf == NULL) { PyErr_NoMemory(); rc = -1; }
    }
    if (rc == 0) {
        double *W = w.data;
        const double *g0 = b[0].data, *fc = b[1].data, *fsp = b[2].data, *fsn = b[3].data;
        const double *v0 = ROW(W, RV, n);
        double *vn = ROW(W, RVN, n), *dq = ROW(W, RDQ, n), *qn = ROW(W, RQN, n);
        double *pos = buf, *neg = buf + n, *f = buf + 2 * n, *dv = buf + 3 * n,
               *vfree = buf + 4 * n;
        int reversal = 0;
        for (Py_ssize_t i = 0; i < n; i++) {
            stribeck(v0[i], fc[i], fsp[i], fsn[i], vs, &pos[i], &neg[i]);
            vfree[i] = vn[i];
            f[i] = vn[i] > 0 ? pos[i] : (vn[i] < 0 ? -neg[i] : 0.0);
        }
        for (Py_ssize_t i = 0; i < n; i++) {
            double s = 0.0;
            for (Py_ssize_t j = 0; j < n; j++) s += g0[i * n + j] * f[j];
            dv[i] = -h * s;
            if (!((vfree[i] + dv[i]) * vfree[i] > 0)) reversal = 1;
        }
        if (reversal) {
            for (long it = 0; it < iters; it++) {
                double change = 0.0;
                for (Py_ssize_t i = 0; i < n; i++) {
                    double s = 0.0, gii = h * g0[i * n + i];
                    for (Py_ssize_t j = 0; j < n; j++) s += g0[i * n + j] * f[j];
                    double wv = vfree[i] - (h * s - gii * f[i]);
                    double fi = wv / gii;
                    if (fi < -neg[i]) fi = -neg[i];
                    if (fi > pos[i]) fi = pos[i];
                    double d = fabs(fi - f[i]);
                    if (d > change) change = d;
                    f[i] = fi;
                }
                if (change < tol) break;
            }
            for (Py_ssize_t i = 0; i < n; i++) {
                double s = 0.0;
                for (Py_ssize_t j = 0; j < n; j++) s += g0[i * n + j] * f[j];
                dv[i] = -h * s;
            }
        }
        for (Py_ssize_t i = 0; i < n; i++) {
            int stuck = reversal && f[i] > -neg[i] && f[i] < pos[i];
            double old = dq[i];
            if (stuck) {
                vn[i] = 0.0;
                dq[i] = 0.5 * h * v0[i];
                stuck_count++;
            } else {
                vn[i] = vfree[i] + dv[i];
                dq[i] = old + 0.5 * h * dv[i];
            }
            qn[i] += dq[i] - old;
        }
    }
    if (buf != NULL) PyMem_Free(buf);
    release(b, 4);
    release(&w, 1);
    if (rc < 0) return NULL;
    return PyLong_FromLong(stuck_count);
}

/* rk4_restart(W): the stages' torque back to the applied torque (t1 = tau - fv v). */
static PyObject *py_rk4_restart(PyObject *Py_UNUSED(self), PyObject *const *args,
                                Py_ssize_t nargs) {
    if (nargs != 1) {
        PyErr_SetString(PyExc_TypeError, "rk4_restart(W)");
        return NULL;
    }
    vec w;
    Py_ssize_t n;
    if (workspace(args[0], &w, &n) < 0) return NULL;
    double *W = w.data, *tau = ROW(W, RTAU, n), *t1 = ROW(W, RT1, n);
    const double *tau0 = ROW(W, RTAU0, n), *fv = ROW(W, RFV, n), *v = ROW(W, RV, n);
    for (Py_ssize_t i = 0; i < n; i++) {
        tau[i] = tau0[i];
        t1[i] = tau[i] - fv[i] * v[i];
    }
    release(&w, 1);
    Py_RETURN_NONE;
}

/*
 * clip(out, cmd, x, limit) -> True when a value was clipped: cmd = x and
 * out = clip(x, -limit, limit) (the commanded and the applied torque of a sample).
 */
static PyObject *py_clip(PyObject *Py_UNUSED(self), PyObject *const *args, Py_ssize_t nargs) {
    static const char *const names[] = {"out", "cmd", "x", "limit"};
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "clip(out, cmd, x, limit)");
        return NULL;
    }
    vec b[4];
    if (get_vecs(args, b, 4, 3u, names) < 0) return NULL;
    Py_ssize_t n = b[0].n;
    int rc = check_len(b + 1, 3, n, names + 1);
    int clipped = 0;
    if (rc == 0) {
        for (Py_ssize_t i = 0; i < n; i++) {
            double x = b[2].data[i], lim = b[3].data[i];
            b[1].data[i] = x;
            if (x > lim) { x = lim; clipped = 1; }
            else if (x < -lim) { x = -lim; clipped = 1; }
            b[0].data[i] = x;
        }
    }
    release(b, 4);
    if (rc < 0) return NULL;
    return PyBool_FromLong(clipped);
}

static PyMethodDef methods[] = {
    {"bank_eval", (PyCFunction)(void (*)(void))py_bank_eval, METH_FASTCALL,
     "bank_eval(params, e, de, out): Phi(e, de) of a packed bank into out."},
    {"phi", (PyCFunction)(void (*)(void))py_phi, METH_FASTCALL,
     "phi(params, e, de) -> float: one joint of a packed bank (n = 1) at scalar inputs."},
    {"sfc_accel", (PyCFunction)(void (*)(void))py_sfc_accel, METH_FASTCALL,
     "sfc_accel(params, out, e, v, v_d, a_d): out = a_d + Phi(e, v_d - v)."},
    {"pd_accel", (PyCFunction)(void (*)(void))py_pd_accel, METH_FASTCALL,
     "pd_accel(kp, kv, out, e, v, v_d, a_d): out = a_d + kp e + kv (v_d - v)."},
    {"rk4_begin", (PyCFunction)(void (*)(void))py_rk4_begin, METH_FASTCALL,
     "rk4_begin(W, q, v, tau[, fc, fs_pos, fs_neg, vs]) -> sliding: start an RK4 step."},
    {"rk4_stage", (PyCFunction)(void (*)(void))py_rk4_stage, METH_FASTCALL,
     "rk4_stage(W, a, stage, h): store stage acceleration, form the next stage."},
    {"rk4_end", (PyCFunction)(void (*)(void))py_rk4_end, METH_FASTCALL,
     "rk4_end(W, a4, h) -> (max |v_new|, kept): finish the RK4 step."},
    {"dry_friction", (PyCFunction)(void (*)(void))py_dry_friction, METH_FASTCALL,
     "dry_friction(W, minv, h, fc, fs_pos, fs_neg, vs, iterations, tol) -> stuck joints."},
    {"rk4_restart", (PyCFunction)(void (*)(void))py_rk4_restart, METH_FASTCALL,
     "rk4_restart(W): the stages' torque back to the applied torque."},
    {"clip", (PyCFunction)(void (*)(void))py_clip, METH_FASTCALL,
     "clip(out, cmd, x, limit) -> clipped: cmd = x, out = clip(x, -limit, limit)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_kernels",
    "Hot-path kernels of sfc_pin (fuzzy bank, tracking laws, RK4, friction).", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__kernels(void) {
    PyObject *m = PyModule_Create(&module);
    if (m != NULL && PyModule_AddIntConstant(m, "ROWS", ROWS) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
