/* The forward kinematics of roadheader's compiled kernel (src/roadheader/kinematics/kernel.py), by hand in C:
 * the same arithmetic (loop closure, the six links, the picks carried by the head), the same packed inputs and
 * outputs, so that benchmarks/bench_kernel.py can time the numba kernel against what gcc -O3 -march=native makes
 * of it.  It is a speed anchor, not part of the package: nothing imports it.
 *
 * geo: the kernel's packed geometry (kernel.pack); states (12, n) row-major; r1 (p, 3);
 * links (n, 6, 24), position / velocity / acceleration (n, p, 3), loop (9, n), flags (n); returns the number
 * of flagged states.
 */
#include <math.h>
#include <stdint.h>

enum { UNREACHABLE = 1, SINGULAR = 2, INVALID = 4 };
#define SINGULAR_TOLERANCE 1e-9

typedef struct { double x, y, z; } vec;

static inline vec add(vec a, vec b) { return (vec){a.x + b.x, a.y + b.y, a.z + b.z}; }
static inline vec scale(vec a, double s) { return (vec){a.x * s, a.y * s, a.z * s}; }
static inline vec cross(vec a, vec b) {
    return (vec){a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
static inline vec rot(const double *R, vec x) {
    return (vec){R[0] * x.x + R[1] * x.y + R[2] * x.z, R[3] * x.x + R[4] * x.y + R[5] * x.z,
                 R[6] * x.x + R[7] * x.y + R[8] * x.z};
}
static inline void rot_z(const double *R, double c, double s, double *out) {
    out[0] = R[0] * c + R[1] * s; out[1] = R[1] * c - R[0] * s; out[2] = R[2];
    out[3] = R[3] * c + R[4] * s; out[4] = R[4] * c - R[3] * s; out[5] = R[5];
    out[6] = R[6] * c + R[7] * s; out[7] = R[7] * c - R[6] * s; out[8] = R[8];
}
static inline double half_open(double a) { return a <= -M_PI ? a + 2 * M_PI : a; }

typedef struct { vec o, w, al, v, a; double R[9]; } link;

static inline void store(double *L, const link *b) {
    L[0] = b->o.x; L[1] = b->o.y; L[2] = b->o.z;
    for (int k = 0; k < 9; k++) L[3 + k] = b->R[k];
    L[12] = b->w.x; L[13] = b->w.y; L[14] = b->w.z;
    L[15] = b->al.x; L[16] = b->al.y; L[17] = b->al.z;
    L[18] = b->v.x; L[19] = b->v.y; L[20] = b->v.z;
    L[21] = b->a.x; L[22] = b->a.y; L[23] = b->a.z;
}

/* child origin at rho from the parent's: v += w x rho, a += al x rho + w x (w x rho) */
static inline void carry(const link *p, vec rho, link *c) {
    vec wr = cross(p->w, rho);
    c->o = add(p->o, rho);
    c->v = add(p->v, wr);
    c->a = add(add(p->a, cross(p->al, rho)), cross(p->w, wr));
}
static inline void spin(const link *p, vec u, double rate, double accel, link *c) {
    vec ru = scale(u, rate);
    c->w = add(p->w, ru);
    c->al = add(add(p->al, scale(u, accel)), cross(p->w, ru));
}
static inline void slide(const link *p, vec u, double rate, double accel, link *c) {
    vec ru = scale(u, rate);
    c->v = add(c->v, ru);
    c->a = add(add(c->a, scale(cross(p->w, ru), 2.0)), scale(u, accel));
}

int64_t forward(const double *geo, const double *states, int64_t n, const double *r1, int64_t p, double *links,
                double *position, double *velocity, double *acceleration, double *loop, int8_t *flags) {
    const double l_Z = geo[0], l_J = geo[1], r3x = geo[5], r3y = geo[6], dx = geo[11], dy = geo[12];
    const double A = geo[15], cphi = geo[16], sphi = geo[17], branch = geo[18], lo = geo[19], hi = geo[20];
    int64_t flagged = 0;
    for (int64_t i = 0; i < n; i++) {
        int flag = 0;
        for (int k = 0; k < 12; k++)
            if (!(fabs(states[k * n + i]) <= geo[21 + k])) flag |= INVALID;
        const double th1 = states[0 * n + i], w1 = states[1 * n + i], a1 = states[2 * n + i];
        const double lY = states[3 * n + i], lYd = states[4 * n + i], lYdd = states[5 * n + i];
        const double lS = states[6 * n + i], lSd = states[7 * n + i], lSdd = states[8 * n + i];
        const double th3 = states[9 * n + i], w3 = states[10 * n + i], a3 = states[11 * n + i];
        if (!(geo[33] <= lY && lY <= geo[34] && geo[35] <= lS && lS <= geo[36] && geo[37] <= th1 && th1 <= geo[38]))
            flag |= INVALID;
        /* loop closure */
        double below = (hi - lY) * (hi + lY) / A, above = (lY - lo) * (lY + lo) / A;
        double x = (above - below) / 2;
        if (lY <= 0.0 || lY < lo || lY > hi) { flag |= UNREACHABLE; x = NAN; }
        double root = sqrt(below * above);
        double c2 = cphi * x - branch * sphi * root, s2 = sphi * x + branch * cphi * root;
        double th2 = half_open(atan2(s2, c2));
        double R2r3x = c2 * r3x - s2 * r3y, R2r3y = s2 * r3x + c2 * r3y;
        double g1x = -s2 * r3x - c2 * r3y, g1y = c2 * r3x - s2 * r3y;
        double b1 = dx * g1x + dy * g1y, b2 = -(dx * R2r3x + dy * R2r3y);
        if (root <= SINGULAR_TOLERANCE) { flag |= SINGULAR; b1 = NAN; }
        double cx = dx + R2r3x, cy = dy + R2r3y;
        double th4 = half_open(atan2(cy, cx)), ln = sqrt(cx * cx + cy * cy), c4 = cx / ln, s4 = cy / ln;
        double G1 = -s4 * g1x + c4 * g1y, G2 = s4 * R2r3x - c4 * R2r3y;
        double w2 = lY * lYd / b1, a2 = (lY * lYdd + lYd * lYd - b2 * w2 * w2) / b1;
        double w4 = w2 * G1 / lY, a4 = (a2 * G1 + w2 * w2 * G2 - 2 * lYd * w4) / lY, k2 = lY / b1;
        loop[0 * n + i] = th2; loop[1 * n + i] = w2; loop[2 * n + i] = a2; loop[3 * n + i] = th4;
        loop[4 * n + i] = w4; loop[5 * n + i] = a4; loop[6 * n + i] = b1; loop[7 * n + i] = k2;
        loop[8 * n + i] = k2 * G1 / lY;
        flags[i] = (int8_t)flag;
        flagged += flag != 0;
        /* the chain */
        double c1 = cos(th1), s1 = sin(th1);
        double *L = links + i * 6 * 24;
        link t = {{0, 0, 0}, {0, w1, 0}, {0, a1, 0}, {0, 0, 0}, {0, 0, 0}, {c1, 0, s1, 0, 1, 0, -s1, 0, c1}};
        store(L, &t);
        vec zt = {s1, 0, c1};
        link b;
        carry(&t, (vec){c1 * l_Z, 0, -s1 * l_Z}, &b);
        rot_z(t.R, c2, s2, b.R);
        spin(&t, zt, w2, a2, &b);
        store(L + 24, &b);
        vec xb = {b.R[0], b.R[3], b.R[6]};
        link sl;
        carry(&b, scale(xb, l_J + lS), &sl);
        slide(&b, xb, lSd, lSdd, &sl);
        sl.w = b.w; sl.al = b.al;
        for (int k = 0; k < 9; k++) sl.R[k] = b.R[k];
        store(L + 48, &sl);
        link h;
        carry(&sl, rot(b.R, (vec){geo[2], geo[3], geo[4]}), &h);
        spin(&b, (vec){b.R[2], b.R[5], b.R[8]}, w3, a3, &h);
        rot_z(b.R, cos(th3), sin(th3), h.R);
        store(L + 72, &h);
        link c;
        carry(&t, rot(t.R, (vec){geo[8], geo[9], geo[10]}), &c);
        rot_z(t.R, c4, s4, c.R);
        spin(&t, zt, w4, a4, &c);
        store(L + 96, &c);
        vec xc = {c.R[0], c.R[3], c.R[6]};
        link r;
        carry(&c, scale(xc, lY), &r);
        slide(&c, xc, lYd, lYdd, &r);
        r.w = c.w; r.al = c.al;
        for (int k = 0; k < 9; k++) r.R[k] = c.R[k];
        store(L + 120, &r);
        /* the picks, carried by the head */
        for (int64_t j = 0; j < p; j++) {
            vec q = rot(h.R, (vec){r1[3 * j], r1[3 * j + 1], r1[3 * j + 2]});
            vec wq = cross(h.w, q);
            vec pos = add(h.o, q), vel = add(h.v, wq), acc = add(add(h.a, cross(h.al, q)), cross(h.w, wq));
            double *P = position + (i * p + j) * 3, *V = velocity + (i * p + j) * 3, *Ac = acceleration + (i * p + j) * 3;
            P[0] = pos.x; P[1] = pos.y; P[2] = pos.z;
            V[0] = vel.x; V[1] = vel.y; V[2] = vel.z;
            Ac[0] = acc.x; Ac[1] = acc.y; Ac[2] = acc.z;
        }
    }
    return flagged;
}
