/* The quasi-steady map of planning/steady.py as a CasADi external function, with its first
 * and second derivatives written out (docs/planner.md, "The steady map in C").
 *
 * SteadyMap.c_source prepends the table: NC control points per screw speed, NO outputs, the
 * grid's speed scale SCALE [rad/s] and clustering WARP (planning.steady.grid) and
 * CP[NC][NC][NO], the control points of the bicubic B-spline (left speed, right speed,
 * output), uniform in the grid coordinate s = (NC - 3) / 2 (1 + asinh(omega / SCALE) / WARP). The functions follow CasADi's external-function API
 * (CasADi user guide, "External functions"), three of them:
 *
 *   steady_map          (omega[2]) -> (out[5])
 *   jac_steady_map      (omega[2], out[5, no entries]) -> (d out / d omega [5 x 2])
 *   jac_jac_steady_map  (omega[2], out[5, none], jac[5 x 2, none])
 *                       -> (d jac / d omega [10 x 2], d jac / d out [10 x 5, none])
 *
 * CasADi finds the derivatives by their names (jac_<name>) and builds every directional
 * derivative the NLP needs from them. Each is the derivative of the same cubic pieces as
 * SteadyMap.evaluate, including outside the table, where the end cells are extended.
 */
#include <math.h>

#pragma GCC optimize("O3")  /* the rest of the NLP's code is compiled with -O1 */

#ifndef casadi_real
#define casadi_real double
#endif
#ifndef casadi_int
#define casadi_int long long int
#endif
#if NO != 5
#error "the sparsity patterns below are written for five outputs"
#endif

/* The cell i of the speed *x, the position u in [0, 1) there (a null x is zero) and the
 * grid coordinate's first and second derivatives g, k with respect to the speed; 1 if *x is
 * not finite. */
static int cell(const casadi_real* x, casadi_int* i, casadi_real* u, casadi_real* g,
                casadi_real* k) {
  casadi_real w = x ? *x : 0.0, half = 0.5 * (NC - 3), q, s;
  casadi_int c;
  if (!(fabs(w) < 1e9)) return 1;
  q = sqrt(SCALE * SCALE + w * w);
  s = half * (1.0 + asinh(w / SCALE) / WARP);
  c = (casadi_int)floor(s);
  c = c < 0 ? 0 : (c > NC - 4 ? NC - 4 : c);
  *i = c;
  *u = s - (casadi_real)c;
  *g = half / (WARP * q);
  *k = -*g * w / (q * q);
  return 0;
}

/* The uniform cubic B-spline weights of the cell's four control points (de Boor 1978,
 * ch. IX) and their first and second derivatives with respect to the speed (chain rule
 * through the grid coordinate, ds/domega = g, d2s/domega2 = k). */
static void weights(casadi_real u, casadi_real g, casadi_real k, casadi_real* b,
                    casadi_real* d, casadi_real* h) {
  casadi_real v = 1.0 - u, u2 = u * u, du[4], dd[4];
  casadi_int j;
  b[0] = v * v * v / 6.0;
  b[1] = (3.0 * u2 * u - 6.0 * u2 + 4.0) / 6.0;
  b[2] = (-3.0 * u2 * u + 3.0 * u2 + 3.0 * u + 1.0) / 6.0;
  b[3] = u2 * u / 6.0;
  du[0] = -0.5 * v * v;
  du[1] = 1.5 * u2 - 2.0 * u;
  du[2] = -1.5 * u2 + u + 0.5;
  du[3] = 0.5 * u2;
  dd[0] = v;
  dd[1] = 3.0 * u - 2.0;
  dd[2] = 1.0 - 3.0 * u;
  dd[3] = u;
  for (j = 0; j < 4; ++j) {
    d[j] = du[j] * g;
    h[j] = dd[j] * g * g + du[j] * k;
  }
}

/* t[a][k] = sum_b w[b] CP[il + a][ir + b][k]: the right speed's weights applied. */
static void contract(casadi_int il, casadi_int ir, const casadi_real* w, casadi_real* t) {
  casadi_int a, k;
  for (a = 0; a < 4; ++a) {
    const casadi_real* c = CP + ((il + a) * NC + ir) * NO;
    for (k = 0; k < NO; ++k)
      t[a * NO + k] = w[0] * c[k] + w[1] * c[NO + k] + w[2] * c[2 * NO + k]
                      + w[3] * c[3 * NO + k];
  }
}

/* r[k] = sum_a w[a] t[a][k]: the left speed's weights applied. */
static void combine(const casadi_real* w, const casadi_real* t, casadi_real* r) {
  casadi_int k;
  for (k = 0; k < NO; ++k)
    r[k] = w[0] * t[k] + w[1] * t[NO + k] + w[2] * t[2 * NO + k] + w[3] * t[3 * NO + k];
}

/* The cells and weights of both speeds; 1 if a speed is not finite. */
static int locate(const casadi_real* x, casadi_int* il, casadi_int* ir, casadi_real* wl,
                  casadi_real* wr) {
  casadi_real ul, ur, gl, gr, kl, kr;
  if (cell(x, il, &ul, &gl, &kl) || cell(x ? x + 1 : 0, ir, &ur, &gr, &kr)) return 1;
  weights(ul, gl, kl, wl, wl + 4, wl + 8);
  weights(ur, gr, kr, wr, wr + 4, wr + 8);
  return 0;
}

/* The map (order 0), its Jacobian (1) or the Jacobian's Jacobian (2) at the speeds x into
 * r, column-major; the Jacobian's entry (output k, speed j) is row k + NO j of the last. */
static int evaluate(const casadi_real* x, casadi_real* r, int order) {
  casadi_int il, ir;
  casadi_real wl[12], wr[12], t[4 * NO];
  if (locate(x, &il, &ir, wl, wr)) return 1;
  if (!r) return 0;
  contract(il, ir, wr, t);
  combine(wl + 4 * order, t, r);          /* the value, d/dl or (d/dl)^2 */
  if (order == 0) return 0;
  contract(il, ir, wr + 4, t);
  if (order == 1) {
    combine(wl, t, r + NO);               /* d/dr */
    return 0;
  }
  combine(wl + 4, t, r + NO);             /* d/dr d/dl */
  combine(wl + 4, t, r + 2 * NO);         /* d/dl d/dr */
  contract(il, ir, wr + 8, t);
  combine(wl, t, r + 3 * NO);             /* (d/dr)^2 */
  return 0;
}

int steady_map(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w,
               int mem) {
  return evaluate(arg[0], res[0], 0);
}

int jac_steady_map(const casadi_real** arg, casadi_real** res, casadi_int* iw,
                   casadi_real* w, int mem) {
  return evaluate(arg[0], res[0], 1);
}

int jac_jac_steady_map(const casadi_real** arg, casadi_real** res, casadi_int* iw,
                       casadi_real* w, int mem) {
  return evaluate(arg[0], res[0], 2);
}

/* Sparsity patterns in CasADi's compressed-column form: rows, columns, column offsets,
 * row indices. The nominal inputs of the derivatives (out, jac) are never read, so they
 * have no entries, nor has d jac / d out. */
static const casadi_int speeds[] = {2, 1, 0, 2, 0, 1};
static const casadi_int outputs[] = {NO, 1, 0, NO, 0, 1, 2, 3, 4};
static const casadi_int no_outputs[] = {NO, 1, 0, 0};
static const casadi_int jacobian[] = {NO, 2, 0, NO, 2 * NO, 0, 1, 2, 3, 4, 0, 1, 2, 3, 4};
static const casadi_int no_jacobian[] = {NO, 2, 0, 0, 0};
static const casadi_int hessian[] = {2 * NO, 2, 0, 2 * NO, 4 * NO,
                                     0, 1, 2, 3, 4, 5, 6, 7, 8, 9,
                                     0, 1, 2, 3, 4, 5, 6, 7, 8, 9};
static const casadi_int no_hessian[] = {2 * NO, NO, 0, 0, 0, 0, 0, 0};

casadi_int steady_map_n_in(void) { return 1; }
casadi_int steady_map_n_out(void) { return 1; }
const casadi_int* steady_map_sparsity_in(casadi_int i) { return i == 0 ? speeds : 0; }
const casadi_int* steady_map_sparsity_out(casadi_int i) { return i == 0 ? outputs : 0; }

casadi_int jac_steady_map_n_in(void) { return 2; }
casadi_int jac_steady_map_n_out(void) { return 1; }
const casadi_int* jac_steady_map_sparsity_in(casadi_int i) {
  return i == 0 ? speeds : (i == 1 ? no_outputs : 0);
}
const casadi_int* jac_steady_map_sparsity_out(casadi_int i) { return i == 0 ? jacobian : 0; }

casadi_int jac_jac_steady_map_n_in(void) { return 3; }
casadi_int jac_jac_steady_map_n_out(void) { return 2; }
const casadi_int* jac_jac_steady_map_sparsity_in(casadi_int i) {
  return i == 0 ? speeds : (i == 1 ? no_outputs : (i == 2 ? no_jacobian : 0));
}
const casadi_int* jac_jac_steady_map_sparsity_out(casadi_int i) {
  return i == 0 ? hessian : (i == 1 ? no_hessian : 0);
}
