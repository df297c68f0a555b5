/* The compiled loops of sampeff, in C: built by the package's build (setuptools), loaded
 * with ctypes by sampeff/_native.py.
 *
 * Each function is the same arithmetic, in the same order, as the numba twin it replaces
 * (kernels.py, _chartsnb.py, _aggregatenb.py, io/_objnb.py) and as the numpy reference paths,
 * so results are bit for bit those of the numba code.  Compile without -ffast-math and
 * with -ffp-contract=off: no fused multiply-adds, IEEE order of operations.
 *
 * min and max follow Python's builtins (as numba compiles them): max(acc, v) is v only
 * when v > acc, so a NaN never replaces an accumulator.
 *
 * Index arrays into vertices and UVs (faces, uv_faces, face_texture) are int32, as the
 * meshes hold them; ids of faces are int64.  Indices are read as unsigned (a negative one
 * is past every end) and range-checked where the numba code checked them.  Functions return -1 (done) or the first bad row, unless noted.
 * ctypes releases the GIL around every call, so a caller may run disjoint ranges of the
 * per-face loops on several threads.
 */

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define PMAX(acc, v) ((v) > (acc) ? (v) : (acc))
#define PMIN(acc, v) ((v) < (acc) ? (v) : (acc))

/* --------------------------------------------------------------------- per-face kernel */

#define SPLIT 134217729.0 /* 2**27 + 1 */

typedef struct {
    double rtol, noise, max_stretch;
    int64_t max_steps;
} Tolerances;

static inline void two_product(double a, double b, double *p, double *e) {
    *p = a * b;
    double ca = SPLIT * a, ah = ca - (ca - a), al = a - ah;
    double cb = SPLIT * b, bh = cb - (cb - b), bl = b - bh;
    *e = ((ah * bh - *p) + ah * bl + al * bh) + al * bl;
}

static inline void reduce_coef(double *pa0, double *pa1, double *pb0, double *pb1, double e1x,
                               double e1y, double e1z, double e2x, double e2y, double e2z,
                               int64_t max_steps) {
    double a0 = *pa0, a1 = *pa1, b0 = *pb0, b1 = *pb1, t;
    double ux = e1x * a0 + e2x * a1, uy = e1y * a0 + e2y * a1, uz = e1z * a0 + e2z * a1;
    double vx = e1x * b0 + e2x * b1, vy = e1y * b0 + e2y * b1, vz = e1z * b0 + e2z * b1;
    double uu = ux * ux + uy * uy + uz * uz;
    double vv = vx * vx + vy * vy + vz * vz;
#define SWAP_UV()                                                                            \
    do {                                                                                     \
        t = a0; a0 = b0; b0 = t; t = a1; a1 = b1; b1 = t;                                    \
        t = ux; ux = vx; vx = t; t = uy; uy = vy; vy = t; t = uz; uz = vz; vz = t;           \
        t = uu; uu = vv; vv = t;                                                             \
    } while (0)
    if (vv < uu) SWAP_UV();
    if (uu > 0.0 && isfinite(uu) && isfinite(vv)) {
        for (int64_t s = 0; s < max_steps; s++) {
            double dot = ux * vx + uy * vy + uz * vz;
            if (2.0 * fabs(dot) <= uu) break;
            double mu = rint(dot / uu), p, e;
            if (mu == 0.0) break;
            two_product(mu, a0, &p, &e);
            b0 = (b0 - p) - e;
            two_product(mu, a1, &p, &e);
            b1 = (b1 - p) - e;
            vx = e1x * b0 + e2x * b1;
            vy = e1y * b0 + e2y * b1;
            vz = e1z * b0 + e2z * b1;
            vv = vx * vx + vy * vy + vz * vz;
            if (vv < uu)
                SWAP_UV();
            else
                break;
        }
    }
#undef SWAP_UV
    *pa0 = a0; *pa1 = a1; *pb0 = b0; *pb1 = b1;
}

static inline void lattice_reduce(double a0, double a1, double b0, double b1, double e1x,
                                  double e1y, double e1z, double e2x, double e2y, double e2z,
                                  double det, int64_t max_steps, double *uu_o, double *tau_o) {
    reduce_coef(&a0, &a1, &b0, &b1, e1x, e1y, e1z, e2x, e2y, e2z, max_steps);
    double ux = (e1x * a0 + e2x * a1) / det;
    double uy = (e1y * a0 + e2y * a1) / det;
    double uz = (e1z * a0 + e2z * a1) / det;
    double vx = (e1x * b0 + e2x * b1) / det;
    double vy = (e1y * b0 + e2y * b1) / det;
    double vz = (e1z * b0 + e2z * b1) / det;
    double cx = uy * vz - uz * vy;
    double cy = uz * vx - ux * vz;
    double cz = ux * vy - uy * vx;
    double uu = ux * ux + uy * uy + uz * uz, vv = vx * vx + vy * vy + vz * vz;
    *uu_o = PMIN(uu, vv);
    *tau_o = sqrt(cx * cx + cy * cy + cz * cz);
}

typedef struct {
    int ok, deg_uv, deg_3d;
    double area3, uvarea, sx, sy, sz, tx, ty, tz;
    double e1x, e1y, e1z, e2x, e2y, e2z, d1s, d1t, d2s, d2t, det;
} Face;

typedef struct {
    const double *vertices;
    uint64_t n_vertices;
    const int32_t *faces;
    const double *uv;
    uint64_t n_uv;
    const int32_t *uv_faces;
    const double *tex_size;
    const int32_t *face_texture;
    int64_t n_face_texture;
    const double *basis;
    int64_t rect;
    const double *tol; /* rtol, coordinate noise, max stretch, max reduction steps */
} Mesh;

static inline double max_abs(const double *x, int n) {
    double acc = fabs(x[0]);
    for (int k = 1; k < n; k++) acc = PMAX(acc, fabs(x[k]));
    return acc;
}

static inline void jacobian(const Mesh *m, int64_t i, Face *o) {
    double rtol = m->tol[0];
    uint64_t f0 = (uint64_t)m->faces[3 * i], f1 = (uint64_t)m->faces[3 * i + 1],
             f2 = (uint64_t)m->faces[3 * i + 2];
    uint64_t g0 = (uint64_t)m->uv_faces[3 * i], g1 = (uint64_t)m->uv_faces[3 * i + 1],
             g2 = (uint64_t)m->uv_faces[3 * i + 2];
    uint64_t nv = m->n_vertices, nt = m->n_uv;
    o->ok = f0 < nv && f1 < nv && f2 < nv && g0 < nt && g1 < nt && g2 < nt;
    if (!o->ok) return;
    const double *p0 = m->vertices + 3 * f0, *p1 = m->vertices + 3 * f1,
                 *p2 = m->vertices + 3 * f2;
    double x0 = p0[0], y0 = p0[1], z0 = p0[2], x1 = p1[0], y1 = p1[1], z1 = p1[2];
    double x2 = p2[0], y2 = p2[1], z2 = p2[2];
    double e1x = x1 - x0, e1y = y1 - y0, e1z = z1 - z0;
    double e2x = x2 - x0, e2y = y2 - y0, e2z = z2 - z0;
    int64_t t = m->face_texture[m->n_face_texture > 1 ? i : 0];
    double w = m->tex_size[2 * t], h = m->tex_size[2 * t + 1];
    const double *q0 = m->uv + 2 * g0, *q1 = m->uv + 2 * g1, *q2 = m->uv + 2 * g2;
    double s0 = q0[0], t0 = q0[1];
    double d1s = (q1[0] - s0) * w, d1t = (q1[1] - t0) * h;
    double d2s = (q2[0] - s0) * w, d2t = (q2[1] - t0) * h;
    double det = d1s * d2t - d1t * d2s;
    double uvn = sqrt(d1s * d1s + d1t * d1t) * sqrt(d2s * d2s + d2t * d2t);
    int deg_uv = !(fabs(det) > rtol * uvn);
    double cx = e1y * e2z - e1z * e2y;
    double cy = e1z * e2x - e1x * e2z;
    double cz = e1x * e2y - e1y * e2x;
    double cn = sqrt(cx * cx + cy * cy + cz * cz);
    double n1 = sqrt(e1x * e1x + e1y * e1y + e1z * e1z);
    double n2 = sqrt(e2x * e2x + e2y * e2y + e2z * e2z);
    double corners[9] = {x0, y0, z0, x1, y1, z1, x2, y2, z2};
    double r_3d = max_abs(corners, 9);
    o->deg_3d = !(cn > rtol * (n1 * n2) && cn > m->tol[1] * r_3d * (n1 + n2));
    double sx = 0.0, sy = 0.0, sz = 0.0, tx = 0.0, ty = 0.0, tz = 0.0;
    if (!deg_uv) {
        double inv = 1.0 / det;
        sx = (e1x * d2t - e2x * d1t) * inv;
        sy = (e1y * d2t - e2y * d1t) * inv;
        sz = (e1z * d2t - e2z * d1t) * inv;
        tx = (e2x * d1s - e1x * d2s) * inv;
        ty = (e2y * d1s - e1y * d2s) * inv;
        tz = (e2z * d1s - e1z * d2s) * inv;
        double st[6] = {sx, sy, sz, tx, ty, tz};
        double big = max_abs(st, 6);
        deg_uv = !(big <= m->tol[2]);
    }
    o->deg_uv = deg_uv;
    o->area3 = 0.5 * cn;
    o->uvarea = 0.5 * det;
    o->sx = sx; o->sy = sy; o->sz = sz; o->tx = tx; o->ty = ty; o->tz = tz;
    o->e1x = e1x; o->e1y = e1y; o->e1z = e1z; o->e2x = e2x; o->e2y = e2y; o->e2z = e2z;
    o->d1s = d1s; o->d1t = d1t; o->d2s = d2s; o->d2t = d2t; o->det = det;
}

static inline void gamma_tau(const Mesh *m, const Face *f, double *gamma, double *tau) {
    int64_t steps = (int64_t)m->tol[3];
    double uu, t;
    lattice_reduce(f->d2t, -f->d1t, -f->d2s, f->d1s, f->e1x, f->e1y, f->e1z, f->e2x, f->e2y,
                   f->e2z, f->det, steps, &uu, &t);
    *tau = t;
    if (m->rect) {
        *gamma = t / sqrt(uu);
        return;
    }
    const double *L = m->basis;
    double l00 = L[0], l01 = L[1], l10 = L[2], l11 = L[3], uu_l, tau_l;
    lattice_reduce(f->d2t * l00 - f->d2s * l10, -f->d1t * l00 + f->d1s * l10,
                   f->d2t * l01 - f->d2s * l11, -f->d1t * l01 + f->d1s * l11, f->e1x, f->e1y,
                   f->e1z, f->e2x, f->e2y, f->e2z, f->det, steps, &uu_l, &tau_l);
    *gamma = tau_l / sqrt(uu_l);
}

static inline double lambda1(double a, double b, double c) {
    double d = a - c, r;
    if (fabs(d) < 1e150 && fabs(b) < 1e150)
        r = sqrt(d * d + 4.0 * (b * b));
    else
        r = hypot(d, 2.0 * b);
    return sqrt(0.5 * ((a + c) + r));
}

/* rows[0..5] = lambda1, lambda2, isotropy, gamma, area_3d, uv_area; rows[6..9] = a, b, c,
 * tau (NULL unless full); flags = degenerate_uv, degenerate_3d (bytes). */
int64_t sampeff_metrics(const Mesh *m, int64_t start, int64_t stop, double **rows,
                        uint8_t *deg_uv_o, uint8_t *deg_3d_o) {
    int full = rows[6] != NULL;
    double *lam1_o = rows[0], *lam2_o = rows[1], *iso_o = rows[2], *gamma_o = rows[3];
    double *area3_o = rows[4], *uvarea_o = rows[5];
    double *a_o = rows[6], *b_o = rows[7], *c_o = rows[8], *tau_o = rows[9];
    Face f;
    for (int64_t i = start; i < stop; i++) {
        jacobian(m, i, &f);
        if (!f.ok) return i;
        area3_o[i] = f.area3;
        uvarea_o[i] = f.uvarea;
        deg_uv_o[i] = f.deg_uv && !f.deg_3d;
        deg_3d_o[i] = (uint8_t)f.deg_3d;
        if (f.deg_uv) {
            double g = f.deg_3d ? 0.0 : INFINITY;
            if (full) {
                a_o[i] = NAN;
                b_o[i] = NAN;
                c_o[i] = NAN;
                tau_o[i] = g;
            }
            lam1_o[i] = g;
            lam2_o[i] = f.deg_3d ? 0.0 : NAN;
            iso_o[i] = NAN;
            gamma_o[i] = g;
            continue;
        }
        double a = f.sx * f.sx + f.sy * f.sy + f.sz * f.sz;
        double b = f.sx * f.tx + f.sy * f.ty + f.sz * f.tz;
        double c = f.tx * f.tx + f.ty * f.ty + f.tz * f.tz;
        if (full) {
            a_o[i] = a;
            b_o[i] = b;
            c_o[i] = c;
        }
        if (f.deg_3d) {
            if (full) tau_o[i] = 0.0;
            lam1_o[i] = 0.0;
            lam2_o[i] = 0.0;
            iso_o[i] = NAN;
            gamma_o[i] = 0.0;
            continue;
        }
        double gamma, tau;
        gamma_tau(m, &f, &gamma, &tau);
        double lam1 = lambda1(a, b, c);
        double lam2 = 0.0;
        if (lam1 > 0.0) {
            double r = tau / lam1;
            lam2 = PMIN(r, lam1);
        }
        if (full) tau_o[i] = tau;
        lam1_o[i] = lam1;
        lam2_o[i] = lam2;
        iso_o[i] = lam1 > 0.0 ? lam2 / lam1 : NAN;
        gamma_o[i] = gamma;
    }
    return -1;
}

int64_t sampeff_bounds(const Mesh *m, int64_t start, int64_t stop, double *out) {
    Face f;
    for (int64_t i = start; i < stop; i++) {
        jacobian(m, i, &f);
        if (!f.ok) return i;
        if (f.deg_3d)
            out[i] = 0.0;
        else if (f.deg_uv)
            out[i] = INFINITY;
        else {
            double a = f.sx * f.sx + f.sy * f.sy + f.sz * f.sz;
            double b = f.sx * f.tx + f.sy * f.ty + f.sz * f.tz;
            double c = f.tx * f.tx + f.ty * f.ty + f.tz * f.tz;
            out[i] = lambda1(a, b, c);
        }
    }
    return -1;
}

/* gamma[j] (and area[j], deg_uv[j] when not NULL) of faces idx[j], j in [start, stop) */
int64_t sampeff_gammas(const Mesh *m, const int64_t *idx, int64_t start, int64_t stop,
                       double *gamma, double *area, uint8_t *deg_uv) {
    Face f;
    for (int64_t j = start; j < stop; j++) {
        int64_t i = idx[j];
        jacobian(m, i, &f);
        if (!f.ok) return i;
        if (area != NULL) {
            area[j] = f.area3;
            deg_uv[j] = f.deg_uv && !f.deg_3d;
        }
        if (f.deg_3d)
            gamma[j] = 0.0;
        else if (f.deg_uv)
            gamma[j] = INFINITY;
        else {
            double g, t;
            gamma_tau(m, &f, &g, &t);
            gamma[j] = g;
        }
    }
    return -1;
}

/* ------------------------------------------------------------------------------- welds */

/* The weld and the charts are memory-latency bound (a hash table or a bucket per row, far
 * from the last one): they prefetch what the rows ahead will touch, and the charts split
 * their work by welded vertex so that threads never write the same slot. */
#if defined(_MSC_VER)
#include <intrin.h>
#define PREFETCH(p) _mm_prefetch((const char *)(p), _MM_HINT_T0)
static inline int32_t load_relaxed(int32_t *p) { return *(volatile int32_t *)p; }
static inline void store_relaxed(int32_t *p, int32_t v) { *(volatile int32_t *)p = v; }
static inline int swap_root(int32_t *p, int32_t expected, int32_t desired) {
    return _InterlockedCompareExchange((volatile long *)p, desired, expected) == expected;
}
#else
#define PREFETCH(p) __builtin_prefetch(p)
static inline int32_t load_relaxed(int32_t *p) { return __atomic_load_n(p, __ATOMIC_RELAXED); }
static inline void store_relaxed(int32_t *p, int32_t v) { __atomic_store_n(p, v, __ATOMIC_RELAXED); }
static inline int swap_root(int32_t *p, int32_t expected, int32_t desired) {
    return __atomic_compare_exchange_n(p, &expected, desired, 0, __ATOMIC_ACQ_REL,
                                       __ATOMIC_RELAXED);
}
#endif

#define MUL 0x9E3779B97F4A7C15ULL
#define MIX 0xBF58476D1CE4E5B9ULL
#define LOW32 0xFFFFFFFFULL
#define NEG_ZERO 0x8000000000000000ULL
#define BLOCK 64

static inline uint64_t row_hash(const uint64_t *row, int64_t d) {
    uint64_t h = 0;
    for (int64_t k = 0; k < d; k++) {
        uint64_t b = row[k];
        if (b == NEG_ZERO) b = 0;
        h = (h ^ b) * MUL;
        h = (h ^ (h >> 30)) * MIX;
    }
    return h ^ (h >> 27);
}

/* Open addressing on the rows' bit patterns, each row's slot prefetched a block ahead: the
 * number of distinct rows (ids numbered by first occurrence), or -1 once the probes pass
 * max_probes; work[0] = probes made. */
int64_t sampeff_weld(const uint64_t *bits, int64_t n, int64_t d, int64_t *ids,
                     uint64_t *table, int64_t size, int64_t max_probes, int64_t *work) {
    uint64_t mask = (uint64_t)size - 1;
    int64_t n_distinct = 0, probes = 0;
    uint64_t hashes[BLOCK];
    for (int64_t lo = 0; lo < n; lo += BLOCK) {
        int64_t hi = lo + BLOCK < n ? lo + BLOCK : n;
        for (int64_t i = lo; i < hi; i++) {
            uint64_t h = row_hash(bits + i * d, d);
            hashes[i - lo] = h;
            PREFETCH(table + (h & mask));
        }
        for (int64_t i = lo; i < hi; i++) {
            uint64_t h = hashes[i - lo];
            uint64_t tag = h & ~LOW32, j = h & mask;
            for (;;) {
                probes++;
                uint64_t slot = table[j];
                if (slot == 0) {
                    table[j] = tag | (uint64_t)(i + 1);
                    ids[i] = n_distinct++;
                    break;
                }
                if ((slot & ~LOW32) == tag) {
                    uint64_t r = (slot & LOW32) - 1;
                    int same = 1;
                    for (int64_t k = 0; k < d; k++) {
                        uint64_t a = bits[r * d + k], b = bits[i * d + k];
                        if (a != b && !((a | b) == NEG_ZERO && (a & b) == 0)) {
                            same = 0;
                            break;
                        }
                    }
                    if (same) {
                        ids[i] = ids[r];
                        break;
                    }
                }
                if (probes > max_probes) {
                    work[0] = probes;
                    return -1;
                }
                j = (j + 1) & mask;
            }
        }
    }
    work[0] = probes;
    return n_distinct;
}

/* ------------------------------------------------------------------------------ charts */

/* out[3 i + k] = ids[index[i, k]] for faces [start, stop); -1 or the first face with an
 * index out of range */
int64_t sampeff_corners(const int64_t *ids, int64_t n_ids, const int32_t *index, int64_t start,
                        int64_t stop, int32_t *out) {
    uint64_t nn = (uint64_t)n_ids;
    for (int64_t i = start; i < stop; i++)
        for (int k = 0; k < 3; k++) {
            uint64_t g = (uint64_t)(int64_t)index[3 * i + k];
            if (g >= nn) return i;
            out[3 * i + k] = (int32_t)ids[g];
        }
    return -1;
}

/* Union-find on faces shared by threads: a root only ever links to a smaller root (compare
 * and swap), so every chart's root is its smallest face whatever the order of the unions;
 * path halving stores ancestors only, which is safe under races. */
static inline uint64_t find_root(int32_t *parent, uint64_t i, int64_t *steps) {
    for (;;) {
        uint64_t p = (uint64_t)load_relaxed(parent + i);
        if (p == i) return i;
        uint64_t g = (uint64_t)load_relaxed(parent + p);
        (*steps)++;
        if (g != p) store_relaxed(parent + i, (int32_t)g);
        i = g;
    }
}

static inline void union_sets(int32_t *parent, uint64_t a, uint64_t b, int64_t *steps) {
    for (;;) {
        uint64_t ra = find_root(parent, a, steps), rb = find_root(parent, b, steps);
        if (ra == rb) return;
        uint64_t hi = ra > rb ? ra : rb, lo = ra < rb ? ra : rb;
        if (swap_root(parent + hi, (int32_t)hi, (int32_t)lo)) return;
        a = hi;
        b = lo;
    }
}

#define EDGE_FIELDS 6
#define SMALL_BUCKET 16

static inline int rec_less(const uint64_t *rec, int64_t p, int64_t q) {
    for (int c = 0; c < EDGE_FIELDS; c++) {
        uint64_t a = rec[p * EDGE_FIELDS + c], b = rec[q * EDGE_FIELDS + c];
        if (a != b) return a < b;
    }
    return 0;
}

/* bottom-up merge sort of perm[0..k) by the records (stable) */
static void sort_records(const uint64_t *rec, int64_t *perm, int64_t *tmp, int64_t k) {
    int64_t *src = perm, *dst = tmp;
    for (int64_t width = 1; width < k; width *= 2) {
        for (int64_t lo = 0; lo < k; lo += 2 * width) {
            int64_t mid = lo + width < k ? lo + width : k;
            int64_t hi = lo + 2 * width < k ? lo + 2 * width : k;
            int64_t a = lo, b = mid, o = lo;
            while (a < mid && b < hi) dst[o++] = rec_less(rec, src[b], src[a]) ? src[b++] : src[a++];
            while (a < mid) dst[o++] = src[a++];
            while (b < hi) dst[o++] = src[b++];
        }
        int64_t *t = src;
        src = dst;
        dst = t;
    }
    if (src != perm) memcpy(perm, src, (size_t)k * sizeof(int64_t));
}

static inline int uv_less(const uint64_t *ub, const int32_t *uv_faces, uint64_t f, uint64_t ka,
                          uint64_t kb) {
    uint64_t ga = (uint64_t)uv_faces[3 * f + ka], gb = (uint64_t)uv_faces[3 * f + kb];
    if (ub[2 * ga] != ub[2 * gb]) return ub[2 * ga] < ub[2 * gb];
    return ub[2 * ga + 1] < ub[2 * gb + 1];
}

/* Every face edge is filed under the welded vertex of its first corner (the smaller one; by
 * UV when both are the same vertex), in three passes over the faces: count, place, join.
 * A call handles the vertices [v_lo, v_hi) only, so calls on disjoint ranges may run on
 * threads at once (each pass after the previous one finished for every range). */
#define EDGE_KEY()                                                                           \
    uint64_t k1 = k < 2 ? k + 1 : 0;                                                         \
    int32_t va = cv[3 * f + k], vb = cv[3 * f + k1];                                         \
    int swapped = va != vb ? vb < va : uv_less(ub, uv_faces, f, k1, k);                      \
    int64_t v = (int64_t)(uint32_t)(swapped ? vb : va)

/* counts[v + 1] = edges filed under v, for v in [v_lo, v_hi) */
void sampeff_edge_count(const int32_t *cv, const uint64_t *ub, const int32_t *uv_faces,
                        int64_t n_f, int64_t v_lo, int64_t v_hi, int64_t *counts) {
    for (uint64_t f = 0; f < (uint64_t)n_f; f++) {
        if ((f & 7) == 0 && f + 16 < (uint64_t)n_f) {
            int64_t w = cv[3 * (f + 16)];
            if (w >= v_lo && w < v_hi) PREFETCH(counts + w + 1);
        }
        for (uint64_t k = 0; k < 3; k++) {
            EDGE_KEY();
            if (v >= v_lo && v < v_hi) counts[v + 1] += 1;
        }
    }
}

/* order[fill[v]++] = 8 face + 4 swapped + k for the edges filed under v in [v_lo, v_hi) */
void sampeff_edge_file(const int32_t *cv, const uint64_t *ub, const int32_t *uv_faces,
                       int64_t n_f, int64_t v_lo, int64_t v_hi, int64_t *fill, int32_t *order) {
    for (uint64_t f = 0; f < (uint64_t)n_f; f++) {
        if ((f & 7) == 0 && f + 16 < (uint64_t)n_f) {
            int64_t w = cv[3 * (f + 16)];
            if (w >= v_lo && w < v_hi) PREFETCH(fill + w);
        }
        for (uint64_t k = 0; k < 3; k++) {
            EDGE_KEY();
            if (v >= v_lo && v < v_hi) order[fill[v]++] = (int32_t)(8 * f + 4 * (uint64_t)swapped + k);
        }
    }
}
#undef EDGE_KEY

/* Faces sharing an edge filed under a vertex of [v_lo, v_hi) are joined in `parent`: a
 * vertex's edges are compared pairwise when few, sorted when many.  0, or -2 when memory
 * runs out.  work: pair tests, merge-sort comparisons (at most), find steps (added to). */
int64_t sampeff_edge_join(const int32_t *cv, const uint64_t *ub, const int32_t *uv_faces,
                          const int64_t *group, const int64_t *offsets, const int32_t *order,
                          int64_t v_lo, int64_t v_hi, int32_t *parent, int64_t *work) {
    int64_t biggest = 1;
    for (int64_t v = v_lo; v < v_hi; v++) biggest = PMAX(biggest, offsets[v + 1] - offsets[v]);
    int64_t *face = malloc((size_t)biggest * sizeof(int64_t));
    uint64_t *rec = malloc((size_t)biggest * EDGE_FIELDS * sizeof(uint64_t));
    int64_t *perm = malloc((size_t)biggest * sizeof(int64_t));
    int64_t *tmp = malloc((size_t)biggest * sizeof(int64_t));
    int64_t pairs = 0, compared = 0, steps = 0, result = -2;
    if (!face || !rec || !perm || !tmp) goto done;
    for (int64_t v = v_lo; v < v_hi; v++) {
        int64_t lo = offsets[v], k = offsets[v + 1] - lo;
        if (v + 4 < v_hi) { /* the next buckets' corners */
            int64_t ahead = offsets[v + 4];
            if (ahead < offsets[v + 5]) {
                uint64_t f = (uint64_t)order[ahead] >> 3;
                PREFETCH(uv_faces + 3 * f);
                PREFETCH(cv + 3 * f);
            }
        }
        if (k < 2) continue;
        for (int64_t j = 0; j < k; j++) {
            uint64_t cd = (uint64_t)order[lo + j];
            uint64_t f = cd >> 3, c = cd & 3, c1 = c < 2 ? c + 1 : 0;
            uint64_t a = (cd & 4) ? c1 : c, b = (cd & 4) ? c : c1;
            uint64_t ga = (uint64_t)uv_faces[3 * f + a], gb = (uint64_t)uv_faces[3 * f + b];
            uint64_t *r = rec + j * EDGE_FIELDS;
            face[j] = (int64_t)f;
            r[0] = (uint64_t)(int64_t)cv[3 * f + b];
            r[1] = ub[2 * ga];
            r[2] = ub[2 * ga + 1];
            r[3] = ub[2 * gb];
            r[4] = ub[2 * gb + 1];
            r[5] = group != NULL ? (uint64_t)group[f] : 0;
        }
        if (k <= SMALL_BUCKET) {
            for (int64_t j = 1; j < k; j++)
                for (int64_t m = 0; m < j; m++) {
                    pairs++;
                    if (memcmp(rec + j * EDGE_FIELDS, rec + m * EDGE_FIELDS,
                               EDGE_FIELDS * sizeof(uint64_t)) != 0)
                        continue;
                    if (face[j] != face[m])
                        union_sets(parent, (uint64_t)face[j], (uint64_t)face[m], &steps);
                    break;
                }
            continue;
        }
        int64_t depth = 1;
        while (((int64_t)1 << depth) < k) depth++;
        for (int64_t j = 0; j < k; j++) perm[j] = j;
        sort_records(rec, perm, tmp, k);
        compared += EDGE_FIELDS * k * depth; /* as the numba code's six stable passes */
        for (int64_t j = 1; j < k; j++) {
            int64_t p = perm[j], q = perm[j - 1];
            if (memcmp(rec + p * EDGE_FIELDS, rec + q * EDGE_FIELDS,
                       EDGE_FIELDS * sizeof(uint64_t)) == 0 &&
                face[p] != face[q])
                union_sets(parent, (uint64_t)face[p], (uint64_t)face[q], &steps);
        }
    }
    result = 0;
done:
    free(face); free(rec); free(perm); free(tmp);
    work[0] += pairs;
    work[1] += compared;
    work[2] += steps;
    return result;
}

/* labels of the faces, charts numbered by their smallest face (every root is one, once the
 * joins are done); the number of charts */
int64_t sampeff_chart_labels(int32_t *parent, int64_t n_f, int64_t *labels, int64_t *work) {
    int64_t n_charts = 0, steps = 0;
    for (int64_t i = 0; i < n_f; i++) {
        uint64_t r = find_root(parent, (uint64_t)i, &steps);
        labels[i] = r == (uint64_t)i ? n_charts++ : labels[r];
    }
    work[2] += steps;
    return n_charts;
}

/* the sums of chart_orientation's np.bincount calls, in face order; -2: out of memory */
int64_t sampeff_orientation(const int64_t *labels, int64_t n, int64_t n_charts,
                            const double *uv_area, uint8_t *mirrored, uint8_t *foldover) {
    int64_t m = n_charts > 0 ? n_charts : 1;
    double *s = calloc((size_t)(4 * m), sizeof(double));
    if (!s) return -2;
    double *pos = s, *neg = s + m, *area_pos = s + 2 * m, *area_neg = s + 3 * m;
    for (int64_t i = 0; i < n; i++) {
        int64_t c = labels[i];
        double a = uv_area[i];
        if (a > 0) {
            pos[c] += 1.0;
            area_pos[c] += a;
        } else if (a < 0) {
            neg[c] += 1.0;
            area_neg[c] += -a;
        }
    }
    for (int64_t c = 0; c < n_charts; c++)
        mirrored[c] = (neg[c] > pos[c]) || (neg[c] == pos[c] && area_neg[c] > area_pos[c]);
    for (int64_t i = 0; i < n; i++) {
        double a = uv_area[i];
        double mm = mirrored[labels[i]] ? -1.0 : 1.0;
        double sg = a > 0 ? 1.0 : (a < 0 ? -1.0 : 0.0);
        foldover[i] = sg != 0.0 && sg != mm;
    }
    free(s);
    return -1;
}

/* ---------------------------------------------------------------------------- coverage */

/* Threads.  A threaded loop runs parts of its range on threads (the calling thread takes
 * the first).  Where a part reduces floats, the parts are fixed blocks of items, whose
 * number depends on the input's size (and the block size the caller passes), never on the
 * number of threads, and the block results are combined in block order: the results are
 * the same bits for any number of threads.  Integer counts and disjoint outputs need no
 * such care.  Without POSIX threads (or when a thread cannot start) the parts run on the
 * calling thread, with the same results. */

#ifndef _WIN32
#include <pthread.h>
#endif

#define MAX_THREADS 64
/* partial results the blocked reductions may keep (blocks x slots per block) */
#define PARTIAL_SLOTS (1 << 20)

typedef void (*part_fn)(void *ctx, int64_t part);

typedef struct {
    part_fn fn;
    void *ctx;
    int64_t lo, hi;
} Span;

static void *run_span(void *arg) {
    Span *s = (Span *)arg;
    for (int64_t p = s->lo; p < s->hi; p++) s->fn(s->ctx, p);
    return NULL;
}

/* fn(ctx, p) for every part p in [0, n_parts), contiguous runs of parts on n_threads */
static void run_parts(part_fn fn, void *ctx, int64_t n_parts, int64_t n_threads) {
    if (n_threads > n_parts) n_threads = n_parts;
    if (n_threads > MAX_THREADS) n_threads = MAX_THREADS;
    Span spans[MAX_THREADS];
    for (int64_t t = 0; t < n_threads; t++) {
        spans[t].fn = fn;
        spans[t].ctx = ctx;
        spans[t].lo = n_parts * t / n_threads;
        spans[t].hi = n_parts * (t + 1) / n_threads;
    }
    if (n_threads <= 1) {
        Span all = {fn, ctx, 0, n_parts};
        run_span(&all);
        return;
    }
#ifndef _WIN32
    pthread_t tid[MAX_THREADS];
    int started[MAX_THREADS];
    for (int64_t t = 1; t < n_threads; t++)
        started[t] = pthread_create(&tid[t], NULL, run_span, &spans[t]) == 0;
    run_span(&spans[0]);
    for (int64_t t = 1; t < n_threads; t++) {
        if (started[t])
            pthread_join(tid[t], NULL);
        else
            run_span(&spans[t]);
    }
#else
    for (int64_t t = 0; t < n_threads; t++) run_span(&spans[t]);
#endif
}

/* blocks of at least `block` of n items, at most PARTIAL_SLOTS / slots of them */
static int64_t block_count(int64_t n, int64_t block, int64_t slots) {
    int64_t nb = n / (block > 0 ? block : 1);
    int64_t cap = PARTIAL_SLOTS / (slots > 0 ? slots : 1);
    if (nb > cap) nb = cap;
    return nb > 0 ? nb : 1;
}

/* first item of block b of n_blocks over n items */
static inline int64_t block_start(int64_t n, int64_t n_blocks, int64_t b) {
    int64_t extra = n % n_blocks;
    return (n / n_blocks) * b + (b < extra ? b : extra);
}

static inline int64_t pymod(int64_t a, int64_t b) {
    int64_t r = a % b;
    return (r != 0 && ((r < 0) != (b < 0))) ? r + b : r;
}

/* The arrays and the grid transform of the coverage loops */
typedef struct {
    const double *uv;
    const int32_t *uv_faces;
    const int64_t *face_ids;
    int64_t n;
    double shift[2], scale[2], res;
    int divide[2];
} Grid;

static void grid_init(Grid *g, const double *uv, const int32_t *uv_faces, int64_t n_faces,
                      const int64_t *face_ids, int64_t n_ids, const double *shift,
                      const double *scale, int64_t res) {
    g->uv = uv;
    g->uv_faces = uv_faces;
    g->face_ids = face_ids;
    g->n = face_ids == NULL ? n_faces : n_ids;
    g->res = (double)res;
    for (int d = 0; d < 2; d++) {
        g->shift[d] = shift[d];
        g->scale[d] = scale[d];
        g->divide[d] = scale[d] != 1.0; /* x / 1.0 is x: the same bits without the division */
    }
}

/* corner k of the j-th face in pixels: ((uv - shift) / scale) * res, as domain_corners */
static inline void grid_corners(const Grid *g, int64_t j, double *px, double *py) {
    int64_t i = g->face_ids == NULL ? j : g->face_ids[j];
    for (int k = 0; k < 3; k++) {
        int64_t c = g->uv_faces[3 * i + k];
        double x = g->uv[2 * c] - g->shift[0], y = g->uv[2 * c + 1] - g->shift[1];
        if (g->divide[0]) x = x / g->scale[0];
        if (g->divide[1]) y = y / g->scale[1];
        px[k] = x * g->res;
        py[k] = y * g->res;
    }
}

typedef struct {
    Grid g;
    const uint8_t *has_tests;
    uint8_t *has_out;
    int64_t res, n_parts, count_all;
    int64_t **hits;
    double *tested, max_candidates;
    int *stopped;
} Raster;

static void raster_part(void *ctx, int64_t part) {
    Raster *r = (Raster *)ctx;
    const Grid *g = &r->g;
    int64_t res = r->res, *hits = r->hits[part];
    double px[3], py[3], tested = 0.0;
    int64_t start = block_start(g->n, r->n_parts, part);
    int64_t stop = block_start(g->n, r->n_parts, part + 1);
    int stopped = 0;
    for (int64_t j = start; j < stop; j++) {
        if (r->has_tests != NULL && !r->has_tests[j]) continue; /* no pixel centre to test */
        grid_corners(g, j, px, py);
        double xmin = PMIN(PMIN(px[0], px[1]), px[2]), xmax = PMAX(PMAX(px[0], px[1]), px[2]);
        double ymin = PMIN(PMIN(py[0], py[1]), py[2]), ymax = PMAX(PMAX(py[0], py[1]), py[2]);
        double fx_lo = floor(xmin - 0.5) + 1, fx_hi = floor(xmax - 0.5);
        double fy_lo = floor(ymin - 0.5) + 1, fy_hi = floor(ymax - 0.5);
        int some = fx_hi >= fx_lo && fy_hi >= fy_lo;
        if (r->has_out != NULL) r->has_out[j] = (uint8_t)some;
        if (!some) continue; /* no pixel centre: nothing to count or test */
        tested += (fx_hi - fx_lo + 1) * (fy_hi - fy_lo + 1);
        if (tested > r->max_candidates) {
            stopped = 1;
            if (!r->count_all) break;
        }
        if (stopped) continue; /* counting the tests only */
        int64_t x_lo = (int64_t)fx_lo, x_hi = (int64_t)fx_hi;
        int64_t y_lo = (int64_t)fy_lo, y_hi = (int64_t)fy_hi;
        double area = (px[1] - px[0]) * (py[2] - py[0]) - (py[1] - py[0]) * (px[2] - px[0]);
        if (area == 0) continue;
        if (area < 0) {
            double t = px[1]; px[1] = px[2]; px[2] = t;
            t = py[1]; py[1] = py[2]; py[2] = t;
        }
        for (int64_t y = y_lo; y <= y_hi; y++) {
            double cy = (double)y + 0.5;
            for (int64_t x = x_lo; x <= x_hi; x++) {
                double cx = (double)x + 0.5;
                int inside = 1;
                for (int k = 0; k < 3; k++) {
                    double ax = px[k], ay = py[k], bx = px[(k + 1) % 3], by = py[(k + 1) % 3];
                    double dx = bx - ax, dy = by - ay;
                    double e = dx * (cy - ay) - dy * (cx - ax);
                    int top_left = (dy < 0) || (dy == 0 && dx < 0);
                    if (!((e > 0) || (e == 0 && top_left))) {
                        inside = 0;
                        break;
                    }
                }
                if (inside) { /* (inside the grid, as mostly: no division) */
                    int64_t yy = y >= 0 && y < res ? y : pymod(y, res);
                    int64_t xx = x >= 0 && x < res ? x : pymod(x, res);
                    hits[yy * res + xx] += 1;
                }
            }
        }
    }
    r->tested[part] = tested;
    r->stopped[part] = stopped;
}

/* 1: rasterized into hits (the pixel centres of every face, counted); 0: the candidate
 * tests passed max_candidates (hits partial).  has_tests (or NULL): the faces with pixel
 * centres to test, from sampeff_candidate_tests on the same grid; the others are skipped.
 * count_all: past max_candidates, count the tests of every face (into *tests, and the
 * faces with any into has_out when not NULL) without rasterizing more.  Each thread counts
 * into its own grid (integer counts: the same sums in any order; fewer threads when grids
 * cannot be had). */
int64_t sampeff_raster(const double *uv, const int32_t *uv_faces, int64_t n_faces,
                       const int64_t *face_ids, int64_t n_ids, const double *shift,
                       const double *scale, int64_t res, int64_t *hits,
                       double max_candidates, const uint8_t *has_tests, int64_t count_all,
                       uint8_t *has_out, double *tests, int64_t n_threads) {
    Raster r;
    grid_init(&r.g, uv, uv_faces, n_faces, face_ids, n_ids, shift, scale, res);
    r.has_tests = has_tests;
    r.has_out = has_out;
    r.count_all = count_all;
    int64_t parts = n_threads < 1 ? 1 : n_threads > MAX_THREADS ? MAX_THREADS : n_threads;
    if (parts > r.g.n) parts = r.g.n > 0 ? r.g.n : 1;
    int64_t *grids[MAX_THREADS];
    double tested[MAX_THREADS];
    int stopped[MAX_THREADS];
    size_t cells = (size_t)res * (size_t)res;
    grids[0] = hits;
    for (int64_t p = 1; p < parts; p++) {
        grids[p] = calloc(cells > 0 ? cells : 1, sizeof(int64_t));
        if (!grids[p]) { /* fewer threads then */
            parts = p;
            break;
        }
    }
    r.res = res;
    r.n_parts = parts;
    r.hits = grids;
    r.tested = tested;
    r.stopped = stopped;
    r.max_candidates = max_candidates;
    run_parts(raster_part, &r, parts, parts);
    double total = 0.0;
    int ok = 1;
    for (int64_t p = 0; p < parts; p++) {
        total += tested[p];
        if (stopped[p]) ok = 0;
    }
    if (tests != NULL) *tests = total;
    for (int64_t p = 1; p < parts; p++) {
        if (ok)
            for (size_t c = 0; c < cells; c++) hits[c] += grids[p][c];
        free(grids[p]);
    }
    return ok && !(total > max_candidates);
}

typedef struct {
    Grid g;
    int64_t n_blocks;
    double *tested;
    uint8_t *has_tests;
} Candidates;

static void candidates_block(void *ctx, int64_t b) {
    Candidates *c = (Candidates *)ctx;
    double px[3], py[3], tested = 0.0;
    int64_t start = block_start(c->g.n, c->n_blocks, b);
    int64_t stop = block_start(c->g.n, c->n_blocks, b + 1);
    for (int64_t j = start; j < stop; j++) {
        grid_corners(&c->g, j, px, py);
        double x_min = INFINITY, y_min = INFINITY, x_max = -INFINITY, y_max = -INFINITY;
        for (int k = 0; k < 3; k++) {
            x_min = PMIN(x_min, px[k]);
            x_max = PMAX(x_max, px[k]);
            y_min = PMIN(y_min, py[k]);
            y_max = PMAX(y_max, py[k]);
        }
        double x_lo = floor(x_min - 0.5) + 1, x_hi = floor(x_max - 0.5);
        double y_lo = floor(y_min - 0.5) + 1, y_hi = floor(y_max - 0.5);
        int some = x_hi >= x_lo && y_hi >= y_lo;
        if (some) tested += (x_hi - x_lo + 1) * (y_hi - y_lo + 1);
        if (c->has_tests != NULL) c->has_tests[j] = (uint8_t)some;
    }
    c->tested[b] = tested;
}

/* the pixel tests sampeff_raster makes on a res grid (bounding boxes); blocks of `block`
 * faces, summed in block order; has_tests (or NULL): whether each face has any; -1: out
 * of memory */
double sampeff_candidate_tests(const double *uv, const int32_t *uv_faces, int64_t n_faces,
                               const int64_t *face_ids, int64_t n_ids, const double *shift,
                               const double *scale, int64_t res, uint8_t *has_tests,
                               int64_t block, int64_t n_threads) {
    Candidates c;
    grid_init(&c.g, uv, uv_faces, n_faces, face_ids, n_ids, shift, scale, res);
    c.has_tests = has_tests;
    c.n_blocks = block_count(c.g.n, block, 1);
    c.tested = malloc((size_t)c.n_blocks * sizeof(double));
    if (!c.tested) return -1.0;
    run_parts(candidates_block, &c, c.n_blocks, n_threads);
    double tested = 0.0;
    for (int64_t b = 0; b < c.n_blocks; b++) tested += c.tested[b];
    free(c.tested);
    return tested;
}

typedef struct {
    const double *uv;
    const int32_t *uv_faces;
    const int64_t *face_ids;
    int64_t n, n_blocks;
    double *lo, *hi; /* 2 per block */
} Bounds;

static void bounds_block(void *ctx, int64_t b) {
    Bounds *s = (Bounds *)ctx;
    double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    int64_t start = block_start(s->n, s->n_blocks, b), stop = block_start(s->n, s->n_blocks, b + 1);
    for (int64_t j = start; j < stop; j++) {
        int64_t i = s->face_ids[j];
        for (int k = 0; k < 3; k++) {
            int64_t g = s->uv_faces[3 * i + k];
            for (int d = 0; d < 2; d++) {
                double x = s->uv[2 * g + d];
                lo[d] = PMIN(lo[d], x);
                hi[d] = PMAX(hi[d], x);
            }
        }
    }
    for (int d = 0; d < 2; d++) {
        s->lo[2 * b + d] = lo[d];
        s->hi[2 * b + d] = hi[d];
    }
}

/* lo/hi (in: the starting values) updated with the UV corners of the faces face_ids; the
 * blocks' extremes are taken in block order; -1, or -2: out of memory */
int64_t sampeff_corner_bounds(const double *uv, const int32_t *uv_faces,
                              const int64_t *face_ids, int64_t n_ids, double *lo, double *hi,
                              int64_t block, int64_t n_threads) {
    Bounds s = {uv, uv_faces, face_ids, n_ids, block_count(n_ids, block, 4), NULL, NULL};
    s.lo = malloc((size_t)s.n_blocks * 2 * sizeof(double));
    s.hi = malloc((size_t)s.n_blocks * 2 * sizeof(double));
    if (!s.lo || !s.hi) {
        free(s.lo);
        free(s.hi);
        return -2;
    }
    run_parts(bounds_block, &s, s.n_blocks, n_threads);
    for (int64_t b = 0; b < s.n_blocks; b++)
        for (int d = 0; d < 2; d++) {
            lo[d] = PMIN(lo[d], s.lo[2 * b + d]);
            hi[d] = PMAX(hi[d], s.hi[2 * b + d]);
        }
    free(s.lo);
    free(s.hi);
    return -1;
}

typedef struct {
    const double *uv;
    const int32_t *uv_faces;
    int64_t n_uv, n, n_parts;
    uint8_t *flag, *out;
} Outside;

static void outside_flags(void *ctx, int64_t p) {
    Outside *s = (Outside *)ctx;
    int64_t stop = block_start(s->n_uv, s->n_parts, p + 1);
    for (int64_t g = block_start(s->n_uv, s->n_parts, p); g < stop; g++) {
        double u = s->uv[2 * g], v = s->uv[2 * g + 1];
        s->flag[g] = u < 0.0 || u > 1.0 || v < 0.0 || v > 1.0;
    }
}

static void outside_faces(void *ctx, int64_t p) {
    Outside *s = (Outside *)ctx;
    const int32_t *f = s->uv_faces;
    const uint8_t *flag = s->flag;
    int64_t stop = block_start(s->n, s->n_parts, p + 1);
    for (int64_t i = block_start(s->n, s->n_parts, p); i < stop; i++)
        s->out[i] = flag[f[3 * i]] || flag[f[3 * i + 1]] || flag[f[3 * i + 2]];
}

/* out[i]: face i has a UV corner outside [0, 1]^2; -1, or -2: out of memory */
int64_t sampeff_outside(const double *uv, int64_t n_uv, const int32_t *uv_faces, int64_t n,
                        uint8_t *out, int64_t n_threads) {
    Outside s = {uv, uv_faces, n_uv, n, n_threads < 1 ? 1 : n_threads, NULL, out};
    if (s.n_parts > MAX_THREADS) s.n_parts = MAX_THREADS;
    s.flag = malloc((size_t)(n_uv > 0 ? n_uv : 1));
    if (!s.flag) return -2;
    run_parts(outside_flags, &s, s.n_parts, s.n_parts);
    run_parts(outside_faces, &s, s.n_parts, s.n_parts);
    free(s.flag);
    return -1;
}

typedef struct {
    const double *uv;
    const int32_t *uv_faces;
    int64_t n, n_parts;
    double tol;
    int64_t *tile;
    uint8_t *ok;
} Udim;

/* floor(x) as an int64 the way numpy's astype(np.int64) converts it (out of range: the
 * smallest int64, as x86 converts) */
static inline int64_t floor_int(double x) {
    double f = floor(x);
    return f >= -9223372036854775808.0 && f < 9223372036854775808.0 ? (int64_t)f : INT64_MIN;
}

static void udim_part(void *ctx, int64_t p) {
    Udim *s = (Udim *)ctx;
    int64_t stop = block_start(s->n, s->n_parts, p + 1);
    for (int64_t i = block_start(s->n, s->n_parts, p); i < stop; i++) {
        double c[3][2];
        for (int k = 0; k < 3; k++) {
            int64_t g = s->uv_faces[3 * i + k];
            c[k][0] = s->uv[2 * g];
            c[k][1] = s->uv[2 * g + 1];
        }
        int64_t t[2];
        int ok = 1;
        for (int d = 0; d < 2; d++) t[d] = floor_int((c[0][d] + c[1][d] + c[2][d]) / 3);
        ok = t[0] >= 0 && t[0] <= 9 && t[1] >= 0;
        for (int d = 0; d < 2; d++) {
            double lo = (double)t[d] - s->tol;
            double hi = (double)(int64_t)((uint64_t)t[d] + 1) + s->tol;
            for (int k = 0; k < 3; k++) ok = ok && c[k][d] >= lo && c[k][d] <= hi;
        }
        s->tile[i] = (int64_t)(1001 + (uint64_t)t[0] + 10 * (uint64_t)t[1]);
        s->ok[i] = (uint8_t)ok;
    }
}

/* the UDIM tile of each face's centroid (1001 + u + 10 v), and whether the face lies in
 * it (within tol) and the tile in u 0..9, v >= 0: sampeff.domain.udim_tiles, face by face */
void sampeff_udim_tiles(const double *uv, const int32_t *uv_faces, int64_t n, double tol,
                        int64_t *tile, uint8_t *ok, int64_t n_threads) {
    Udim s = {uv, uv_faces, n, n_threads < 1 ? 1 : n_threads, tol, tile, ok};
    if (s.n_parts > MAX_THREADS) s.n_parts = MAX_THREADS;
    run_parts(udim_part, &s, s.n_parts, s.n_parts);
}

/* ------------------------------------------------------------------------- aggregation */

/* smallest value whose weight, with all smaller values' and `below`, reaches target
 * (permutes); the largest value when rounding leaves the target unreached */
static double select_weighted(double *vals, double *wts, int64_t n, double below,
                              double target) {
    int64_t lo = 0, hi = n;
    double best = -INFINITY;
    for (int64_t i = 0; i < n; i++) best = PMAX(best, vals[i]);
    uint64_t seed = 0x2545F4914F6CDD1DULL;
    while (hi > lo) {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        uint64_t span = (uint64_t)(hi - lo);
        double a = vals[lo + (int64_t)(seed % span)];
        double b = vals[lo + (int64_t)((seed >> 21) % span)];
        double c = vals[lo + (int64_t)((seed >> 42) % span)];
        double mn = PMIN(a, b), mx = PMAX(a, b);
        double inner = PMIN(mx, c);
        double p = PMAX(mn, inner);
        int64_t lt = lo, i = lo, gt = hi;
        double w_less = 0.0, w_eq = 0.0, t;
        while (i < gt) {
            double x = vals[i];
            if (x < p) {
                w_less += wts[i];
                t = vals[i]; vals[i] = vals[lt]; vals[lt] = t;
                t = wts[i]; wts[i] = wts[lt]; wts[lt] = t;
                lt++;
                i++;
            } else if (x > p) {
                gt--;
                t = vals[i]; vals[i] = vals[gt]; vals[gt] = t;
                t = wts[i]; wts[i] = wts[gt]; wts[gt] = t;
            } else {
                w_eq += wts[i];
                i++;
            }
        }
        if (lt > lo && below + w_less >= target)
            hi = lt;
        else if (below + w_less + w_eq >= target)
            return p;
        else {
            below += w_less + w_eq;
            lo = gt;
        }
    }
    return best;
}

/* Weighted selection over fixed blocks of faces: (0) the key range of a fixed sample of
 * the faces, (1) each block's count, weight and key range, and its weight and count per
 * bucket of that range, (2) the faces of the bucket that holds the target gathered in face
 * order, then selected as above.  Every weight is summed in face order within a block and over blocks in block
 * order: the same bits for any number of threads.  NaN values sort last, as in numpy. */

#define N_BUCKETS 4096
#define SAMPLE_STRIDE 64

typedef struct {
    const double *values, *weights, *lam1, *lam2;
    const uint8_t *mask;
    int64_t n, n_blocks;
    int64_t *count, *count_nan;
    double *total, *w_nan;
    uint64_t *kmin, *kmax;
    uint64_t kbase;
    int shift, pass;
    double *hist_w;
    int64_t *hist_c;
    int64_t bucket[2], *offset[2];
    double *vals[2], *wts[2];
} Select;

/* key order is the order of the doubles (NaN aside; -0.0 is made 0.0 before) */
static inline uint64_t order_key(double v) {
    uint64_t u;
    memcpy(&u, &v, sizeof u);
    return (u >> 63) ? ~u : (u | 0x8000000000000000ULL);
}

static inline double key_value(uint64_t k) {
    uint64_t u = (k >> 63) ? (k & 0x7FFFFFFFFFFFFFFFULL) : ~k;
    double v;
    memcpy(&v, &u, sizeof v);
    return v;
}

/* face i's value and weight when it is selected (mask, weight > 0); values NULL: the mean
 * squared singular value 0.5 (λ1² + λ2²), λ2 as np.nan_to_num(λ2, nan=0.0) makes it */
static inline int select_value(const Select *s, int64_t i, double *v, double *w) {
    if (s->mask != NULL && !s->mask[i]) return 0;
    double wi = s->weights[i];
    if (!(wi > 0)) return 0;
    double x;
    if (s->values != NULL) {
        x = s->values[i];
    } else {
        double l1 = s->lam1[i], l2 = s->lam2[i];
        if (isnan(l2))
            l2 = 0.0;
        else if (isinf(l2))
            l2 = l2 > 0 ? DBL_MAX : -DBL_MAX;
        x = 0.5 * (l1 * l1 + l2 * l2);
    }
    *v = x + 0.0;
    *w = wi;
    return 1;
}

/* the bucket of key k: the sampled key range in N_BUCKETS, keys outside it in the first
 * and the last (still in key order) */
static inline int64_t bucket_of(const Select *s, uint64_t k) {
    if (k < s->kbase) return 0;
    uint64_t bk = (k - s->kbase) >> s->shift;
    return bk < N_BUCKETS ? (int64_t)bk : N_BUCKETS - 1;
}

static void select_block(void *ctx, int64_t b) {
    Select *s = (Select *)ctx;
    int64_t start = block_start(s->n, s->n_blocks, b), stop = block_start(s->n, s->n_blocks, b + 1);
    double v, w;
    if (s->pass == 1) {
        int64_t count = 0, count_nan = 0;
        double total = 0.0, w_nan = 0.0;
        uint64_t kmin = UINT64_MAX, kmax = 0;
        double *hw = s->hist_w + b * N_BUCKETS;
        int64_t *hc = s->hist_c + b * N_BUCKETS;
        memset(hw, 0, N_BUCKETS * sizeof(double));
        memset(hc, 0, N_BUCKETS * sizeof(int64_t));
        for (int64_t i = start; i < stop; i++) {
            if (!select_value(s, i, &v, &w)) continue;
            count++;
            total += w;
            if (isnan(v)) {
                count_nan++;
                w_nan += w;
                continue;
            }
            uint64_t k = order_key(v);
            kmin = k < kmin ? k : kmin;
            kmax = k > kmax ? k : kmax;
            int64_t bk = bucket_of(s, k);
            hw[bk] += w;
            hc[bk]++;
        }
        s->count[b] = count;
        s->count_nan[b] = count_nan;
        s->total[b] = total;
        s->w_nan[b] = w_nan;
        s->kmin[b] = kmin;
        s->kmax[b] = kmax;
    } else {
        int64_t at[2] = {s->offset[0][b], s->offset[1][b]};
        for (int64_t i = start; i < stop; i++) {
            if (!select_value(s, i, &v, &w) || isnan(v)) continue;
            int64_t bk = bucket_of(s, order_key(v));
            for (int d = 0; d < 2; d++)
                if (bk == s->bucket[d]) {
                    s->vals[d][at[d]] = v;
                    s->wts[d][at[d]] = w;
                    at[d]++;
                }
        }
    }
}

/* the bucket where the weight, from the smallest values (descending 0) or the largest
 * (1), reaches target; below: the weight of the buckets before it; -1: none does */
static int64_t target_bucket(const double *hw, const int64_t *hc, double target, int desc,
                             double *below) {
    double acc = 0.0;
    for (int64_t j = 0; j < N_BUCKETS; j++) {
        int64_t bk = desc ? N_BUCKETS - 1 - j : j;
        if (hc[bk] == 0) continue;
        if (acc + hw[bk] >= target) {
            *below = acc;
            return bk;
        }
        acc += hw[bk];
    }
    *below = acc;
    return -1;
}

/* out[0] = the q quantile (the smallest value whose weight, with all smaller values',
 * reaches q of the total); with share >= 0 also out[1] = the value where the largest values
 * reach share of the weight; out[2] = the total weight.  sign -1: out[0] = that top value
 * alone.  values NULL: the values are 0.5 (lam1² + lam2²).  Faces in blocks of `block`
 * (at least).  Returns -1, or -2 out of memory. */
int64_t sampeff_quantiles(const double *values, const double *weights, const uint8_t *mask,
                          int64_t n, double q, double share, double sign, double *out,
                          const double *lam1, const double *lam2, int64_t block,
                          int64_t n_threads) {
    Select s;
    memset(&s, 0, sizeof s);
    s.values = values;
    s.weights = weights;
    s.lam1 = lam1;
    s.lam2 = lam2;
    s.mask = mask;
    s.n = n;
    s.n_blocks = block_count(n, block, N_BUCKETS);
    int64_t nb = s.n_blocks, ret = -2;
    s.count = malloc((size_t)nb * 2 * sizeof(int64_t));
    s.total = malloc((size_t)nb * 2 * sizeof(double));
    s.kmin = malloc((size_t)nb * 2 * sizeof(uint64_t));
    s.hist_w = malloc((size_t)nb * N_BUCKETS * sizeof(double));
    s.hist_c = malloc((size_t)nb * N_BUCKETS * sizeof(int64_t));
    s.offset[0] = malloc((size_t)nb * 2 * sizeof(int64_t));
    double *hw = malloc(N_BUCKETS * sizeof(double));
    int64_t *hc = malloc(N_BUCKETS * sizeof(int64_t));
    if (!s.count || !s.total || !s.kmin || !s.hist_w || !s.hist_c || !s.offset[0] || !hw || !hc)
        goto done;
    s.count_nan = s.count + nb;
    s.w_nan = s.total + nb;
    s.kmax = s.kmin + nb;
    s.offset[1] = s.offset[0] + nb;
    /* the key range of a sample (every SAMPLE_STRIDE-th face), widened by an eighth each
     * way: the buckets then spread the bulk of the values */
    uint64_t smin = UINT64_MAX, smax = 0;
    for (int64_t i = 0; i < n; i += SAMPLE_STRIDE) {
        double v, w;
        if (!select_value(&s, i, &v, &w) || isnan(v)) continue;
        uint64_t k = order_key(v);
        smin = k < smin ? k : smin;
        smax = k > smax ? k : smax;
    }
    if (smin > smax) { /* no sample: the whole key range */
        s.kbase = 0;
        s.shift = 52;
    } else {
        uint64_t span = smax - smin, margin;
        if (span < (1ULL << 44)) span = 1ULL << 44; /* (about 1/256 of a value's size) */
        margin = span >> 3;
        s.kbase = smin > margin ? smin - margin : 0;
        uint64_t top = smax < UINT64_MAX - margin ? smax + margin : UINT64_MAX;
        s.shift = 0;
        while (((top - s.kbase) >> s.shift) >= N_BUCKETS) s.shift++;
    }
    s.pass = 1;
    run_parts(select_block, &s, nb, n_threads);
    int64_t count = 0, count_nan = 0;
    double total = 0.0;
    uint64_t kmin = UINT64_MAX, kmax = 0;
    for (int64_t b = 0; b < nb; b++) {
        count += s.count[b];
        count_nan += s.count_nan[b];
        total += s.total[b];
        kmin = s.kmin[b] < kmin ? s.kmin[b] : kmin;
        kmax = s.kmax[b] > kmax ? s.kmax[b] : kmax;
    }
    out[0] = NAN;
    out[1] = NAN;
    out[2] = total;
    ret = -1;
    if (count == 0) goto done;
    double target[2] = {sign < 0 ? -1.0 : q * total, share * total};
    int want[2] = {sign >= 0, share >= 0 || sign < 0};
    int64_t found[2] = {-1, -1};
    double below[2] = {0.0, 0.0};
    if (count > count_nan) {
        for (int64_t j = 0; j < N_BUCKETS; j++) {
            double w = 0.0;
            int64_t c = 0;
            for (int64_t b = 0; b < nb; b++) {
                w += s.hist_w[b * N_BUCKETS + j];
                c += s.hist_c[b * N_BUCKETS + j];
            }
            hw[j] = w;
            hc[j] = c;
        }
        for (int d = 0; d < 2; d++)
            if (want[d]) found[d] = target_bucket(hw, hc, target[d], d, &below[d]);
    }
    for (int d = 0; d < 2; d++) {
        s.bucket[d] = found[d];
        int64_t size = found[d] >= 0 ? hc[found[d]] : 0, at = 0;
        for (int64_t b = 0; b < nb; b++) {
            s.offset[d][b] = at;
            if (found[d] >= 0) at += s.hist_c[b * N_BUCKETS + found[d]];
        }
        s.vals[d] = malloc((size_t)(size > 0 ? size : 1) * sizeof(double));
        s.wts[d] = malloc((size_t)(size > 0 ? size : 1) * sizeof(double));
        if (!s.vals[d] || !s.wts[d]) ret = -2;
    }
    if (ret == -2) goto done;
    if (found[0] >= 0 || found[1] >= 0) {
        s.pass = 2;
        run_parts(select_block, &s, nb, n_threads);
    }
    double result[2] = {NAN, NAN};
    for (int d = 0; d < 2; d++) {
        if (!want[d]) continue;
        if (found[d] < 0) { /* NaN values hold the target, or rounding left it unreached */
            result[d] = count_nan > 0 ? NAN : key_value(d ? kmin : kmax);
            continue;
        }
        int64_t size = hc[found[d]];
        if (d == 0) {
            result[d] = select_weighted(s.vals[d], s.wts[d], size, below[d], target[d]);
        } else {
            for (int64_t i = 0; i < size; i++) s.vals[d][i] = -s.vals[d][i];
            result[d] = -select_weighted(s.vals[d], s.wts[d], size, below[d], target[d]);
        }
    }
    if (sign < 0) {
        out[0] = result[1];
    } else {
        out[0] = result[0];
        if (share >= 0) out[1] = result[1];
    }
done:
    free(s.count);
    free(s.total);
    free(s.kmin);
    free(s.hist_w);
    free(s.hist_c);
    free(s.offset[0]);
    free(hw);
    free(hc);
    for (int d = 0; d < 2; d++) {
        free(s.vals[d]);
        free(s.wts[d]);
    }
    return ret;
}

/* the indices 0..n-1 grouped by key, each group ascending (a stable counting sort; keys
 * outside [0, n_keys) in no group): group k is order[starts[k] .. starts[k + 1]).
 * Returns -1, or -2: out of memory */
int64_t sampeff_group_order(const int64_t *keys, int64_t n, int64_t n_keys, int64_t *starts,
                            int64_t *order) {
    int64_t *at = calloc((size_t)(n_keys > 0 ? n_keys : 1), sizeof(int64_t));
    if (!at) return -2;
    for (int64_t i = 0; i < n; i++) {
        int64_t k = keys[i];
        if (k >= 0 && k < n_keys) at[k]++;
    }
    int64_t total = 0;
    for (int64_t k = 0; k < n_keys; k++) {
        int64_t c = at[k];
        starts[k] = total;
        at[k] = total;
        total += c;
    }
    starts[n_keys] = total;
    for (int64_t i = 0; i < n; i++) {
        int64_t k = keys[i];
        if (k >= 0 && k < n_keys) order[at[k]++] = i;
    }
    free(at);
    return -1;
}

#define N_SUMS 12

static void sums_init(double *o) {
    o[0] = 0.0; o[1] = 0.0; o[2] = -INFINITY; o[3] = -INFINITY; o[4] = 0.0; o[5] = 0.0;
    o[6] = 0.0; o[7] = INFINITY; o[8] = 0.0; o[9] = 0.0; o[10] = -INFINITY; o[11] = 0.0;
}

typedef struct {
    const int64_t *domain;
    const double *gamma, *bound, *area, *lam1, *lam2, *uv_area, *iso;
    const uint8_t *deg_uv;
    int64_t strict, n, n_dom, n_blocks;
    double *part;
} Sums;

static void sums_block(void *ctx, int64_t blk) {
    Sums *s = (Sums *)ctx;
    double *out = s->part + blk * N_SUMS * s->n_dom;
    for (int64_t d = 0; d < s->n_dom; d++) sums_init(out + N_SUMS * d);
    int64_t stop = block_start(s->n, s->n_blocks, blk + 1);
    for (int64_t i = block_start(s->n, s->n_blocks, blk); i < stop; i++) {
        int64_t d = s->domain == NULL ? 0 : s->domain[i];
        if (d < 0) continue;
        double *o = out + N_SUMS * d;
        if (!s->deg_uv[i])
            o[11] += fabs(s->uv_area[i]);
        else if (!s->strict)
            continue;
        double g = s->gamma[i], b = s->bound[i], a = s->area[i];
        o[0] += 1.0;
        o[1] += a;
        o[2] = PMAX(o[2], g);
        o[3] = PMAX(o[3], b);
        if (a > 0) {
            o[4] += a * (g * g);
            o[5] += a * (b * b);
            if (g > 0) o[6] += a / g;
        }
        double iso = s->iso[i];
        if (isfinite(iso)) o[7] = PMIN(o[7], iso);
        if (g > 0) o[8] += fabs(s->uv_area[i]);
        double l1 = s->lam1[i], l2 = s->lam2[i];
        if (isnan(l2)) l2 = 0.0;
        if (a > 0) o[9] += a * (0.5 * (l1 * l1 + l2 * l2));
        o[10] = PMAX(o[10], l1);
    }
}

/* The sums of every domain's scores (aggregate.SUM_FIELDS) in out[12 d ...]: fixed blocks
 * of `block` faces (at least; fewer, larger blocks with many domains), combined in block
 * order.  Returns -1, or -2: out of memory. */
int64_t sampeff_face_sums(const int64_t *domain, int64_t n_faces, const double *gamma,
                          const double *bound, const double *area, const double *lam1,
                          const double *lam2, const double *uv_area, const double *iso,
                          const uint8_t *deg_uv, int64_t strict, double *out, int64_t n_dom,
                          int64_t block, int64_t n_threads) {
    Sums s = {domain, gamma, bound, area, lam1, lam2, uv_area, iso, deg_uv, strict, n_faces,
              n_dom, block_count(n_faces, block, N_SUMS * (n_dom > 0 ? n_dom : 1)), out};
    if (n_dom <= 0) return -1;
    if (s.n_blocks > 1) {
        s.part = malloc((size_t)s.n_blocks * N_SUMS * (size_t)n_dom * sizeof(double));
        if (!s.part) return -2;
    }
    run_parts(sums_block, &s, s.n_blocks, n_threads);
    if (s.n_blocks == 1) return -1;
    for (int64_t d = 0; d < n_dom; d++) {
        double *o = out + N_SUMS * d;
        sums_init(o);
        for (int64_t b = 0; b < s.n_blocks; b++) {
            const double *p = s.part + N_SUMS * (b * n_dom + d);
            for (int f = 0; f < N_SUMS; f++) {
                if (f == 2 || f == 3 || f == 10)
                    o[f] = PMAX(o[f], p[f]);
                else if (f == 7)
                    o[f] = PMIN(o[f], p[f]);
                else
                    o[f] += p[f];
            }
        }
    }
    free(s.part);
    return -1;
}

typedef struct {
    const int64_t *labels;
    const int32_t *texture;
    int64_t n, n_charts, n_parts;
    const uint8_t *use, *foldover, *deg;
    const double *area3, *uv_area, *gamma, *iso;
    int64_t *n_faces, *n_fold, *n_deg, *chart_texture;
    double *a3, *auv, *g2, *gmax, *iso_min;
} Charts;

/* the charts [c0, c1) of part p: every face read, those of other charts skipped, so each
 * chart's sums run in face order as on one thread */
static void chart_part(void *ctx, int64_t p) {
    Charts *s = (Charts *)ctx;
    int64_t c0 = block_start(s->n_charts, s->n_parts, p);
    int64_t c1 = block_start(s->n_charts, s->n_parts, p + 1);
    for (int64_t c = c0; c < c1; c++) {
        s->n_faces[c] = 0; s->a3[c] = 0.0; s->auv[c] = 0.0; s->g2[c] = 0.0; s->gmax[c] = 0.0;
        s->iso_min[c] = INFINITY; s->n_fold[c] = 0; s->n_deg[c] = 0;
    }
    for (int64_t i = 0; i < s->n; i++) {
        int64_t c = s->labels[i];
        if (c < c0 || c >= c1) continue;
        int u = s->use[i];
        double a = u ? s->area3[i] : 0.0, g = u ? s->gamma[i] : 0.0;
        s->n_faces[c] += 1;
        s->a3[c] += a;
        s->auv[c] += u ? fabs(s->uv_area[i]) : 0.0;
        s->g2[c] += a > 0 ? (a * g) * g : 0.0;
        s->gmax[c] = PMAX(s->gmax[c], g);
        double iso = s->iso[i];
        if (u && isfinite(iso)) s->iso_min[c] = PMIN(s->iso_min[c], iso);
        s->n_fold[c] += s->foldover[i];
        s->n_deg[c] += s->deg[i];
        s->chart_texture[c] = s->texture[i];
    }
}

void sampeff_chart_sums(const int64_t *labels, int64_t n, int64_t n_charts, const uint8_t *use,
                        const double *area3, const double *uv_area, const double *gamma,
                        const double *iso, const uint8_t *foldover, const uint8_t *deg,
                        const int32_t *texture, int64_t *n_faces, double *a3, double *auv,
                        double *g2, double *gmax, double *iso_min, int64_t *n_fold,
                        int64_t *n_deg, int64_t *chart_texture, int64_t n_threads) {
    int64_t parts = n_threads < 1 ? 1 : n_threads > MAX_THREADS ? MAX_THREADS : n_threads;
    if (parts > n_charts) parts = n_charts > 0 ? n_charts : 1;
    Charts s = {labels, texture, n, n_charts, parts, use, foldover, deg, area3, uv_area,
                gamma, iso, n_faces, n_fold, n_deg, chart_texture, a3, auv, g2, gmax, iso_min};
    run_parts(chart_part, &s, parts, parts);
}

/* x (index i) into the k largest so far, largest first, ties lower index first (indices
 * come in ascending order) */
static inline void top_insert(double x, int64_t i, int64_t k, int64_t *out_idx, double *top_v,
                              int64_t *n_top) {
    if (*n_top == k && !(x > top_v[k - 1])) return;
    int64_t j = *n_top < k ? *n_top : k - 1;
    while (j > 0 && x > top_v[j - 1]) {
        if (j < k) {
            top_v[j] = top_v[j - 1];
            out_idx[j] = out_idx[j - 1];
        }
        j--;
    }
    top_v[j] = x;
    out_idx[j] = i;
    if (*n_top < k) (*n_top)++;
}

typedef struct {
    const double *values;
    const uint8_t *mask;
    int64_t n, k, n_blocks;
    int64_t *idx, *count;
    double *top;
} TopK;

static void top_block(void *ctx, int64_t b) {
    TopK *s = (TopK *)ctx;
    int64_t *idx = s->idx + b * s->k, n_top = 0;
    double *top = s->top + b * s->k;
    int64_t stop = block_start(s->n, s->n_blocks, b + 1);
    for (int64_t i = block_start(s->n, s->n_blocks, b); i < stop; i++) {
        if (s->mask != NULL && !s->mask[i]) continue;
        top_insert(s->values[i], i, s->k, idx, top, &n_top);
    }
    s->count[b] = n_top;
}

/* indices of the k largest values (mask), largest first, ties lower index first; count.
 * Each block's k largest, merged in block order; -2: out of memory */
int64_t sampeff_top_k(const double *values, int64_t n, const uint8_t *mask, int64_t k,
                      int64_t *out_idx, double *top_v, int64_t block, int64_t n_threads) {
    TopK s = {values, mask, n, k, block_count(n, block, k), NULL, NULL, NULL};
    if (s.n_blocks == 1) { /* one list: straight into the output */
        s.idx = out_idx;
        s.top = top_v;
        int64_t count;
        s.count = &count;
        top_block(&s, 0);
        return count;
    }
    s.idx = malloc((size_t)s.n_blocks * (size_t)k * sizeof(int64_t));
    s.top = malloc((size_t)s.n_blocks * (size_t)k * sizeof(double));
    s.count = malloc((size_t)s.n_blocks * sizeof(int64_t));
    int64_t n_top = -2;
    if (s.idx && s.top && s.count) {
        run_parts(top_block, &s, s.n_blocks, n_threads);
        n_top = 0;
        for (int64_t b = 0; b < s.n_blocks; b++)
            for (int64_t j = 0; j < s.count[b]; j++)
                top_insert(s.top[b * k + j], s.idx[b * k + j], k, out_idx, top_v, &n_top);
    }
    free(s.idx);
    free(s.top);
    free(s.count);
    return n_top;
}

/* --------------------------------------------------------------------------------- OBJ */

enum { K_BARE = -1, K_IGNORED = 0, K_V = 1, K_VT = 2, K_F = 3, K_SPECIAL = 4 };

static inline int is_blank(uint8_t c) {
    return c == 32 || c == 9 || c == 13 || c == 11 || c == 12;
}

static inline int line_kind(const uint8_t *buf, int64_t i, int64_t *body) {
    while (buf[i] == 32 || buf[i] == 9) i++;
    uint8_t c0 = buf[i];
    if (c0 == 118) { /* v */
        uint8_t c1 = buf[i + 1];
        if (c1 <= 32) {
            *body = i + 1;
            return c1 != 10 ? K_V : K_BARE;
        }
        if (c1 == 116 && buf[i + 2] <= 32) {
            *body = i + 2;
            return buf[i + 2] != 10 ? K_VT : K_BARE;
        }
        *body = i;
        return K_IGNORED;
    }
    if (c0 == 102) { /* f */
        uint8_t c1 = buf[i + 1];
        if (c1 <= 32) {
            *body = i + 1;
            return c1 != 10 ? K_F : K_BARE;
        }
        *body = i;
        return K_IGNORED;
    }
    *body = i;
    if (c0 == 117 || c0 == 109) return K_SPECIAL; /* usemtl, mtllib (other u/m statements) */
    return K_IGNORED;
}

/* _objnb.scan: 1, or 0 for a line continuation or a bare keyword line */
int64_t sampeff_obj_scan(const uint8_t *buf, int64_t start, int64_t stop, int64_t *counts,
                         int64_t corners) {
    int64_t i = start;
    while (i < stop) {
        int64_t j;
        int kind = line_kind(buf, i, &j);
        if (kind == K_F) {
            counts[2] += 1;
            if (corners) {
                int64_t n = 0;
                int prev_blank = 1;
                for (;;) {
                    uint8_t c = buf[j];
                    if (c == 10 || c == 35) break;
                    int blank = is_blank(c);
                    if (prev_blank && !blank) n++;
                    prev_blank = blank;
                    j++;
                }
                counts[3] += n;
            } else
                counts[3] += 3;
        } else if (kind == K_V)
            counts[0] += 1;
        else if (kind == K_VT)
            counts[1] += 1;
        else if (kind == K_SPECIAL)
            counts[4] += 1;
        else if (kind == K_BARE)
            return 0;
        while (buf[j] != 10) j++;
        if (buf[j - 1] == 92 || (buf[j - 1] == 13 && buf[j - 2] == 92)) return 0;
        i = j + 1;
    }
    return 1;
}

static const double POW10[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                 1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

/* a decimal at buf[i]: returns ok; *value, *exact, *end */
static inline int parse_number(const uint8_t *buf, int64_t i, double *value, int *exact,
                               int64_t *end) {
    uint8_t c = buf[i];
    int neg = c == 45;
    if (neg || c == 43) c = buf[++i];
    int64_t m = 0, e10 = 0, digits = 0;
    int ex = 1, point = 0;
    for (;;) {
        if (48 <= c && c <= 57) {
            digits++;
            if (m < 900719925474099) {
                m = m * 10 + (c - 48);
                if (point) e10--;
            } else {
                ex = ex && c == 48;
                if (!point) e10++;
            }
        } else if (c == 46 && !point)
            point = 1;
        else
            break;
        c = buf[++i];
    }
    *end = i;
    *exact = 0;
    *value = 0.0;
    if (digits == 0) return 0;
    if (c == 101 || c == 69) {
        c = buf[++i];
        int eneg = c == 45;
        if (eneg || c == 43) c = buf[++i];
        int64_t estart = i, x = 0;
        while (48 <= c && c <= 57) {
            if (x < 100000) x = x * 10 + (c - 48);
            c = buf[++i];
        }
        *end = i;
        if (i == estart) return 0;
        e10 += eneg ? -x : x;
    }
    if (!(is_blank(c) || c == 10 || c == 35)) return 0;
    if (ex && -22 <= e10 && e10 <= 22) {
        double v = e10 >= 0 ? (double)m * POW10[e10] : (double)m / POW10[-e10];
        *value = neg ? -v : v;
        *exact = 1;
    }
    return 1;
}

/* _objnb.fill: 1 (parsed), 0 (not a plain file), 2 (more corners than v_idx holds); the
 * indices int32 (the caller takes files of at most 2**31 v and vt lines here), their bounds
 * from the whole values */
int64_t sampeff_obj_fill(const uint8_t *buf, int64_t start, int64_t stop, int64_t *state,
                         double *vertices, double *uv, int32_t *v_idx, int32_t *vt_idx,
                         int64_t cap_c, int64_t *n_corners, int64_t has_n_corners,
                         int64_t *special, int64_t *hard, int64_t cap_h, int64_t *bounds) {
    int64_t i = start;
    int64_t n_v = state[0], n_vt = state[1], n_f = state[2], n_c = state[3], n_s = state[4],
            n_h = state[5];
    int64_t v_lo = bounds[0], v_hi = bounds[1], t_lo = bounds[2], t_hi = bounds[3];
    while (i < stop) {
        int64_t j;
        int kind = line_kind(buf, i, &j);
        if (kind == K_V || kind == K_VT) {
            int64_t width = kind == K_V ? 3 : 2, row = kind == K_V ? n_v : n_vt, col = 0;
            for (;;) {
                uint8_t c = buf[j];
                while (is_blank(c)) c = buf[++j];
                if (c == 10 || c == 35 || col == width) break;
                double value;
                int exact;
                int64_t end;
                if (!parse_number(buf, j, &value, &exact, &end)) return 0;
                if (!exact) {
                    if (n_h < cap_h) {
                        int64_t *hr = hard + 5 * n_h;
                        hr[0] = kind - K_V;
                        hr[1] = row;
                        hr[2] = col;
                        hr[3] = j;
                        hr[4] = end;
                    }
                    n_h++;
                    value = 0.0;
                }
                if (kind == K_V)
                    vertices[3 * row + col] = value;
                else
                    uv[2 * row + col] = value;
                col++;
                j = end;
            }
            if (col < width) return 0;
            if (kind == K_V)
                n_v++;
            else
                n_vt++;
        } else if (kind == K_F) {
            int64_t count = 0;
            for (;;) {
                uint8_t c = buf[j];
                while (is_blank(c)) c = buf[++j];
                if (c == 10 || c == 35) break;
                int64_t field = 0, a = 0, b = 0;
                for (;;) { /* v/vt[/vn] */
                    int neg = c == 45;
                    if (neg) c = buf[++j];
                    int64_t s = j, x = 0;
                    while (48 <= c && c <= 57) {
                        x = x * 10 + (c - 48);
                        c = buf[++j];
                    }
                    if (j == s || j - s > 18 || (x == 0 && field < 2)) return 0;
                    if (field == 0)
                        a = neg ? -x : x;
                    else if (field == 1)
                        b = neg ? -x : x;
                    field++;
                    if (c == 47 && field < 3) {
                        c = buf[++j];
                        continue;
                    }
                    break;
                }
                if (field < 2 || !(is_blank(c) || c == 10 || c == 35)) return 0;
                if (n_c == cap_c) return 2;
                int64_t va = a > 0 ? a - 1 : a + n_v, tb = b > 0 ? b - 1 : b + n_vt;
                v_idx[n_c] = (int32_t)va; /* past int32: the bounds say out of range */
                vt_idx[n_c] = (int32_t)tb;
                v_lo = PMIN(v_lo, va);
                v_hi = PMAX(v_hi, va);
                t_lo = PMIN(t_lo, tb);
                t_hi = PMAX(t_hi, tb);
                n_c++;
                count++;
            }
            if (count < 3) return 0;
            if (has_n_corners) n_corners[n_f] = count;
            n_f++;
        } else if (kind == K_SPECIAL) {
            special[2 * n_s] = j;
            special[2 * n_s + 1] = n_f;
            n_s++;
        }
        while (buf[j] != 10) j++;
        i = j + 1;
    }
    state[0] = n_v; state[1] = n_vt; state[2] = n_f; state[3] = n_c; state[4] = n_s;
    state[5] = n_h;
    bounds[0] = v_lo; bounds[1] = v_hi; bounds[2] = t_lo; bounds[3] = t_hi;
    return 1;
}

/* --------------------------------------------------------------------- module stub */

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_native_loops",
                                    "sampeff's compiled loops (called through ctypes).", -1,
                                    NULL};

PyMODINIT_FUNC PyInit__native_loops(void) { return PyModule_Create(&module); }
