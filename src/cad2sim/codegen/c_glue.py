"""The C the compiled kernel adds around a model's generated source (``c_source``).

- :data:`BATCH`: the limits check and the scalar batch loops over rows begin..end of an
  (N, DOF) batch, plus the single-configuration entry points ctypes calls with one buffer.
- :data:`LANES_MATH` and :data:`LANES`: the SIMD batches over the walks of
  :mod:`cad2sim.codegen.c_walks`; the vector width is the compiler's (``-march=native``: AVX-512
  8 doubles, AVX/AVX2 4, else 2), sine and cosine from glibc's libmvec where it is linked
  (``CAD2SIM_LIBMVEC``), else a loop over the lanes.
- :data:`PYTHON`: the lean single call, a CPython extension module in the same library.

Each part but the first is compiled only when its macro is defined (``CAD2SIM_LANES``,
``CAD2SIM_PYTHON``): :mod:`cad2sim.codegen.compiler` drops what a machine cannot build.
"""

# before the generated source: Python.h must come before any standard header
PRELUDE = """#if defined(CAD2SIM_PYTHON)
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#endif
"""

# rows begin..end of an (n, DOF) batch; the single_* functions read one buffer (kernel.py)
BATCH = """
#include <stddef.h>
static const double LOWER[CAD2SIM_DOF] = {%(lower)s};
static const double UPPER[CAD2SIM_DOF] = {%(upper)s};

static int outside(const double q[]) {
    for (int i = 0; i < CAD2SIM_DOF; ++i)
        if (q[i] < LOWER[i] || q[i] > UPPER[i]) return 1;
    return 0;
}

/* Poses of the frames sel[0..nsel) into T (n, nsel, 16): mode 0 walks to each frame, mode 1
   walks once for all frames and picks, mode 2 (sel is every frame in order) writes them all. */
int batch_fk(long begin, long end, const double *Q, int nsel, const int *sel, int mode,
             double *T, double (*scratch)[16]) {
    int status = 0;
    for (long i = begin; i < end; ++i) {
        const double *q = Q + (size_t)i * CAD2SIM_DOF;
        double *out = T + (size_t)i * nsel * 16;
        if (outside(q)) status |= 1;
        if (mode == 2) {
            if (cad2sim_fk(q, (double (*)[16])out)) status |= 2;
        } else if (mode == 1) {
            if (cad2sim_fk(q, scratch)) status |= 2;
            for (int s = 0; s < nsel; ++s)
                memcpy(out + 16 * s, scratch[sel[s]], 16 * sizeof(double));
        } else {
            for (int s = 0; s < nsel; ++s)
                if (cad2sim_fk_frame(q, sel[s], out + 16 * s)) status |= 2;
        }
    }
    return status;
}

/* Jacobians of one frame into J (n, 6, DOF). */
int batch_jacobian(long begin, long end, const double *Q, int frame, double *J) {
    int status = 0;
    for (long i = begin; i < end; ++i) {
        const double *q = Q + (size_t)i * CAD2SIM_DOF;
        if (outside(q)) status |= 1;
        if (cad2sim_jacobian(q, frame, J + (size_t)i * 6 * CAD2SIM_DOF)) status |= 2;
    }
    return status;
}

/* Every joint variable into V (n, NV); a loop that cannot be assembled leaves its own NaN. */
int batch_solve(long begin, long end, const double *Q, double *V) {
    int status = 0;
    double dv[NV * DV];
    for (long i = begin; i < end; ++i) {
        const double *q = Q + (size_t)i * CAD2SIM_DOF;
        if (outside(q)) status |= 1;
        if (assemble(q, V + (size_t)i * NV, dv)) status |= 2;
    }
    return status;
}

/* One configuration, all in one buffer W (the Workspace of kernel.py), so that a call from
   Python passes one argument: W[0] the frame count, W[1] the all-frames flag, W[2] the
   Jacobian's frame, then sel[NFRAMES], q[DOF], T[NFRAMES][16], J[6 * DOF], V[NV] and
   scratch[NFRAMES][16]. */
#define W_SEL 3
#define W_Q (W_SEL + CAD2SIM_NFRAMES)
#define W_T (W_Q + CAD2SIM_DOF)
#define W_J (W_T + 16 * CAD2SIM_NFRAMES)
#define W_V (W_J + 6 * CAD2SIM_DOF)
#define W_SCRATCH (W_V + NV)

int single_fk(double *W) {
    int count = (int)W[0], sel[CAD2SIM_NFRAMES];
    for (int s = 0; s < count; ++s) sel[s] = (int)W[W_SEL + s];
    return batch_fk(0, 1, W + W_Q, count, sel, (int)W[1], W + W_T,
                    (double (*)[16])(W + W_SCRATCH));
}

int single_jacobian(double *W) {
    return batch_jacobian(0, 1, W + W_Q, (int)W[2], W + W_J);
}

int single_solve(double *W) {
    return batch_solve(0, 1, W + W_Q, W + W_V);
}
/* Workspace samples (cad2sim.reach) from the poses T (n, 16) and Jacobians J (n, 6, DOF) of
   one frame: the packed voxel id of its origin, the bin of its z axis (a rows x cols table over
   cos(polar angle) and azimuth), and from the eigenvalues of J_v J_v^T (J_v: the position rows)
   over the top `rank` ones, the manipulability and the inverse condition number. */
void reach_samples(long begin, long end, const double *T, const double *J, double voxel,
                   int rank, const long *lookup, int rows, int cols, long long *ids, long *bins,
                   double *manipulability, double *inverse_condition) {
    const long long offset = 1LL << 20;
    const double pi = 3.141592653589793;
    for (long i = begin; i < end; ++i) {
        const double *P = T + (size_t)i * 16, *Jv = J + (size_t)i * 6 * CAD2SIM_DOF;
        long long cell[3];
        for (int k = 0; k < 3; ++k) cell[k] = (long long)floor(P[4 * k + 3] / voxel) + offset;
        ids[i] = (cell[0] << 42) | (cell[1] << 21) | cell[2];
        const double z = P[10], azimuth = atan2(P[6], P[2]);
        long r = (long)((z + 1.0) * (rows / 2.0));
        long c = (long)((azimuth + pi) * (cols / (2.0 * pi)));
        r = r < 0 ? 0 : (r >= rows ? rows - 1 : r);
        c = c < 0 ? 0 : (c >= cols ? cols - 1 : c);
        bins[i] = lookup[r * cols + c];
        double A[3][3];
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b) {
                double sum = 0.0;
                for (int k = 0; k < CAD2SIM_DOF; ++k)
                    sum += Jv[a * CAD2SIM_DOF + k] * Jv[b * CAD2SIM_DOF + k];
                A[a][b] = sum;
            }
        /* eigenvalues of the symmetric 3x3 in closed form (Smith 1961), descending */
        const double q = (A[0][0] + A[1][1] + A[2][2]) / 3.0;
        const double off = A[0][1] * A[0][1] + A[0][2] * A[0][2] + A[1][2] * A[1][2];
        const double d0 = A[0][0] - q, d1 = A[1][1] - q, d2 = A[2][2] - q;
        const double p = sqrt((d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * off) / 6.0);
        double e[3] = {q, q, q};
        if (p > 0.0) {
            const double B00 = d0 / p, B11 = d1 / p, B22 = d2 / p;
            const double B01 = A[0][1] / p, B02 = A[0][2] / p, B12 = A[1][2] / p;
            double h = (B00 * (B11 * B22 - B12 * B12) - B01 * (B01 * B22 - B12 * B02)
                        + B02 * (B01 * B12 - B11 * B02)) / 2.0;
            h = h < -1.0 ? -1.0 : (h > 1.0 ? 1.0 : h);
            const double phi = acos(h) / 3.0;
            e[0] = q + 2.0 * p * cos(phi);
            e[2] = q + 2.0 * p * cos(phi + 2.0 * pi / 3.0);
            e[1] = 3.0 * q - e[0] - e[2];
        }
        double product = 1.0;
        for (int k = 0; k < rank; ++k) {
            if (e[k] < 0.0) e[k] = 0.0;
            product *= e[k];
        }
        manipulability[i] = sqrt(product);
        inverse_condition[i] = e[0] > 0.0 ? sqrt(e[rank - 1] / e[0]) : 0.0;
    }
}
#if defined(CAD2SIM_DYNAMICS)
int has_dynamics(void) { return 1; }
/* Generalized forces into TAU (n, DOF) for the rows of Q, QD, QDD (n, DOF), gravity g[3]. */
int batch_inverse_dynamics(long begin, long end, const double *Q, const double *QD,
                           const double *QDD, const double *g, double *TAU) {
    int status = 0;
    for (long i = begin; i < end; ++i) {
        const size_t at = (size_t)i * CAD2SIM_DOF;
        if (outside(Q + at)) status |= 1;
        if (cad2sim_inverse_dynamics(Q + at, QD + at, QDD + at, g, TAU + at)) status |= 2;
    }
    return status;
}
/* Mass matrices into M (n, DOF, DOF). */
int batch_mass_matrix(long begin, long end, const double *Q, double *M) {
    int status = 0;
    for (long i = begin; i < end; ++i) {
        const double *q = Q + (size_t)i * CAD2SIM_DOF;
        if (outside(q)) status |= 1;
        if (cad2sim_mass_matrix(q, M + (size_t)i * CAD2SIM_DOF * CAD2SIM_DOF)) status |= 2;
    }
    return status;
}
#else
int has_dynamics(void) { return 0; }
#endif
"""

LANES_MATH = """
#if defined(__AVX512F__)
#define LANES 8
#elif defined(__AVX__)
#define LANES 4
#else
#define LANES 2
#endif
typedef double REAL __attribute__((vector_size(8 * LANES)));
static inline REAL lanes_sqrt(REAL x) {
    REAL y;
    for (int l = 0; l < LANES; ++l) y[l] = sqrt(x[l]);
    return y;
}
/* to [-pi, pi), as wrap_angle */
static inline REAL lanes_wrap(REAL x) {
    REAL y;
    for (int l = 0; l < LANES; ++l)
        y[l] = x[l] - 6.283185307179586 * floor((x[l] + 3.141592653589793) / 6.283185307179586);
    return y;
}
#define SQRT lanes_sqrt
#define WRAP lanes_wrap
#if defined(CAD2SIM_LIBMVEC) && defined(__x86_64__)
#if LANES == 8
#define MVEC(f) _ZGVeN8v_##f
#define MVEC2(f) _ZGVeN8vv_##f
#elif defined(__AVX2__)
#define MVEC(f) _ZGVdN4v_##f
#define MVEC2(f) _ZGVdN4vv_##f
#elif LANES == 4
#define MVEC(f) _ZGVcN4v_##f
#define MVEC2(f) _ZGVcN4vv_##f
#else
#define MVEC(f) _ZGVbN2v_##f
#define MVEC2(f) _ZGVbN2vv_##f
#endif
/* const: pure functions of their arguments, so the compiler merges repeated calls */
__attribute__((const)) REAL MVEC(sin)(REAL);
__attribute__((const)) REAL MVEC(cos)(REAL);
__attribute__((const)) REAL MVEC(acos)(REAL);
__attribute__((const)) REAL MVEC2(atan2)(REAL, REAL);
#define SIN MVEC(sin)
#define COS MVEC(cos)
#define ACOS MVEC(acos)
#define ATAN2 MVEC2(atan2)
#else
#define LANEWISE(name, call) \
    static inline REAL name(REAL x) { \
        REAL y; \
        for (int l = 0; l < LANES; ++l) y[l] = call(x[l]); \
        return y; \
    }
LANEWISE(lanes_sin, sin)
LANEWISE(lanes_cos, cos)
LANEWISE(lanes_acos, acos)
static inline REAL lanes_atan2(REAL y, REAL x) {
    REAL a;
    for (int l = 0; l < LANES; ++l) a[l] = atan2(y[l], x[l]);
    return a;
}
#define SIN lanes_sin
#define COS lanes_cos
#define ACOS lanes_acos
#define ATAN2 lanes_atan2
#endif
"""

LANES = """
/* SIMD batches: LANES configurations per walk (the walks and gather are c_walks.py's);
   unused lanes repeat the last configuration and are not written. */
static void spoil(double *out, long stride, long width, int n, int bad) {
    for (int l = 0; l < n; ++l)
        if (bad >> l & 1)
            for (long r = 0; r < width; ++r) out[l * stride + r] = NAN;
}

int lanes(void) { return LANES; }

/* As batch_fk; mode 1 walks all frames into scratch (LANES x NFRAMES x 16) and picks. */
int lanes_fk(long begin, long end, const double *Q, int nsel, const int *sel, int mode,
             double *T, double *scratch) {
    int status = 0, bad;
    REAL v[NV], dv[NV * DV];
    const long stride = (long)nsel * 16;
    for (long i = begin; i < end; i += LANES) {
        const int n = end - i < LANES ? (int)(end - i) : LANES;
        double *out = T + (size_t)i * stride;
        status |= gather(i, n, Q, v, dv, &bad);
        if (mode == 2) {
            lanes_all(v, out, stride, n);
        } else if (mode == 1) {
            lanes_all(v, scratch, 16 * CAD2SIM_NFRAMES, n);
            for (int l = 0; l < n; ++l)
                for (int s = 0; s < nsel; ++s)
                    memcpy(out + l * stride + 16 * s,
                           scratch + 16 * ((long)CAD2SIM_NFRAMES * l + sel[s]),
                           16 * sizeof(double));
        } else {
            for (int s = 0; s < nsel; ++s) lanes_frame(sel[s], v, out + 16 * s, stride, n);
        }
        if (bad) spoil(out, stride, stride, n, bad);
    }
    return status;
}

int lanes_jacobian(long begin, long end, const double *Q, int frame, double *J) {
    int status = 0, bad;
    REAL v[NV], dv[NV * DV];
    const long stride = 6L * CAD2SIM_DOF;
    for (long i = begin; i < end; i += LANES) {
        const int n = end - i < LANES ? (int)(end - i) : LANES;
        double *out = J + (size_t)i * stride;
        status |= gather(i, n, Q, v, dv, &bad);
        lanes_jacobian_of(frame, v, dv, out, stride, n);
        if (bad) spoil(out, stride, stride, n, bad);
    }
    return status;
}
"""

PYTHON = """
/* The lean single call: a CPython extension module in the same library (vectorcall, no
   argument conversion beyond reading q), returning the array itself, or the status bits
   when they are not 0 (the Python side then explains or warns), or None when q is not a
   (DOF,) float array or a list/tuple of DOF numbers (the Python side converts it). */
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>

static int read_values(PyObject *arg, int n, double x[]) {
    if (PyArray_Check(arg)) {
        PyArrayObject *a = (PyArrayObject *)arg;
        if (PyArray_TYPE(a) != NPY_DOUBLE || PyArray_NDIM(a) != 1 ||
            PyArray_DIM(a, 0) != n || !PyArray_ISALIGNED(a))
            return 0;
        const char *p = PyArray_BYTES(a);
        const npy_intp step = PyArray_STRIDE(a, 0);
        for (int k = 0; k < n; ++k) x[k] = *(const double *)(p + k * step);
        return 1;
    }
    if (!PyList_CheckExact(arg) && !PyTuple_CheckExact(arg)) return 0;
    if (PySequence_Fast_GET_SIZE(arg) != n) return 0;
    PyObject **items = PySequence_Fast_ITEMS(arg);
    for (int k = 0; k < n; ++k) {
        x[k] = PyFloat_AsDouble(items[k]);
        if (x[k] == -1.0 && PyErr_Occurred()) { PyErr_Clear(); return 0; }
    }
    return 1;
}
static int read_q(PyObject *arg, double q[CAD2SIM_DOF]) {
    return read_values(arg, CAD2SIM_DOF, q);
}

static int read_frame(PyObject *arg) {
    const long k = PyLong_AsLong(arg);
    if (k == -1 && PyErr_Occurred()) { PyErr_Clear(); return -1; }
    return k >= 0 && k < CAD2SIM_NFRAMES ? (int)k : -1;
}

static PyObject *answer(PyObject *array, int status) {
    if (!status) return array;
    Py_DECREF(array);
    return PyLong_FromLong(status);
}

static PyObject *py_pose(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    double q[CAD2SIM_DOF];
    (void)self;
    if (nargs != 2 || !read_q(args[0], q)) Py_RETURN_NONE;
    const int k = read_frame(args[1]);
    if (k < 0) Py_RETURN_NONE;
    npy_intp shape[2] = {4, 4};
    PyObject *T = PyArray_SimpleNew(2, shape, NPY_DOUBLE);
    if (!T) return NULL;
    const int failed = cad2sim_fk_frame(q, k, (double *)PyArray_DATA((PyArrayObject *)T));
    return answer(T, (outside(q) ? 1 : 0) | (failed ? 2 : 0));
}

static PyObject *py_jacobian(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    double q[CAD2SIM_DOF];
    (void)self;
    if (nargs != 2 || !read_q(args[0], q)) Py_RETURN_NONE;
    const int k = read_frame(args[1]);
    if (k < 0) Py_RETURN_NONE;
    npy_intp shape[2] = {6, CAD2SIM_DOF};
    PyObject *J = PyArray_SimpleNew(2, shape, NPY_DOUBLE);
    if (!J) return NULL;
    const int failed = cad2sim_jacobian(q, k, (double *)PyArray_DATA((PyArrayObject *)J));
    return answer(J, (outside(q) ? 1 : 0) | (failed ? 2 : 0));
}

#if defined(CAD2SIM_DYNAMICS)
static PyObject *py_inverse_dynamics(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    double q[CAD2SIM_DOF], qd[CAD2SIM_DOF], qdd[CAD2SIM_DOF], g[3];
    (void)self;
    if (nargs != 4 || !read_q(args[0], q) || !read_q(args[1], qd) || !read_q(args[2], qdd) ||
        !read_values(args[3], 3, g))
        Py_RETURN_NONE;
    npy_intp shape[1] = {CAD2SIM_DOF};
    PyObject *tau = PyArray_SimpleNew(1, shape, NPY_DOUBLE);
    if (!tau) return NULL;
    const int failed =
        cad2sim_inverse_dynamics(q, qd, qdd, g, (double *)PyArray_DATA((PyArrayObject *)tau));
    return answer(tau, (outside(q) ? 1 : 0) | (failed ? 2 : 0));
}

static PyObject *py_mass_matrix(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    double q[CAD2SIM_DOF];
    (void)self;
    if (nargs != 1 || !read_q(args[0], q)) Py_RETURN_NONE;
    npy_intp shape[2] = {CAD2SIM_DOF, CAD2SIM_DOF};
    PyObject *M = PyArray_SimpleNew(2, shape, NPY_DOUBLE);
    if (!M) return NULL;
    const int failed = cad2sim_mass_matrix(q, (double *)PyArray_DATA((PyArrayObject *)M));
    return answer(M, (outside(q) ? 1 : 0) | (failed ? 2 : 0));
}
#endif

static PyMethodDef methods[] = {
    {"pose", (PyCFunction)(void (*)(void))py_pose, METH_FASTCALL, "pose(q, frame) -> (4, 4)"},
    {"jacobian", (PyCFunction)(void (*)(void))py_jacobian, METH_FASTCALL,
     "jacobian(q, frame) -> (6, DOF)"},
#if defined(CAD2SIM_DYNAMICS)
    {"inverse_dynamics", (PyCFunction)(void (*)(void))py_inverse_dynamics, METH_FASTCALL,
     "inverse_dynamics(q, qd, qdd, g) -> (DOF,)"},
    {"mass_matrix", (PyCFunction)(void (*)(void))py_mass_matrix, METH_FASTCALL,
     "mass_matrix(q) -> (DOF, DOF)"},
#endif
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, CAD2SIM_MODULE, NULL, -1, methods};

PyMODINIT_FUNC CAD2SIM_INIT(void) {
    import_array();
    return PyModule_Create(&module);
}
"""


def glue(lower: str, upper: str, lanes: str, module: str, dynamics: bool) -> str:
    """Everything after the generated source: ``lower``/``upper`` the limits as C numbers,
    ``lanes`` the SIMD walks, ``module`` the extension module's name; ``dynamics``: whether
    the source has the dynamics functions."""
    return "\n".join(
        [
            "#define CAD2SIM_DYNAMICS 1" if dynamics else "",
            BATCH % {"lower": lower, "upper": upper},
            "#if defined(CAD2SIM_LANES)",
            LANES_MATH,
            lanes,
            LANES,
            "#else",
            "int lanes(void) { return 0; }",
            "#endif",
            "#if defined(CAD2SIM_PYTHON)",
            f'#define CAD2SIM_MODULE "{module}"',
            f"#define CAD2SIM_INIT PyInit_{module}",
            PYTHON,
            "#endif",
            "",
        ]
    )
