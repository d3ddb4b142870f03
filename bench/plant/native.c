/*
 * Native fast path of bench.plant: n physics steps with the Magic Formula tyres,
 * the bump/rebound stops and the tip margins computed every step, without
 * returning to Python in between.
 *
 * This is a line-by-line port of numpy_tyre_step (bench/plant/reference.py),
 * Tyres.forces (bench/plant/tyre.py) and the stop / tip-margin functions of
 * bench/plant/geometry.py, which stay the reference implementation:
 * tests/native_test.py checks that both give the same trace. Compiled on first
 * use by bench/plant/native.py against the libmujoco of the installed wheel.
 */
#include <math.h>
#include <mujoco/mujoco.h>

typedef struct {
  int wheel_b[4], carrier_b[4], spin_dof[4], touch_adr[4], brake_actadr[4];
  int susp_qpos[4], susp_dof[4];
  int chassis;
  double r, kb, mu, vmin, half_width, arm;
  double bump[4], rebound[4]; /* free travel m, stroke m, k1 N/m, k3 N/m^3 */
  double ca_scale[4], inv_a4fz0[4], inv_fz0[4];
  double c_kappa, kx2, kx3, cy, ey, ey2, cx, ex, ex2, ky4, dmu, dmu_x, muyx;
  double rbx1, rbx2, cxa, rex1, rex2, rby1, rby2, cyk, rey1, rey2;
  double fz[4], fx[4], fy[4], kappa[4], alpha[4], lift[4];
  double stop[4], contact[12], margin[2];
  /* swing-arm geometry per corner (hinge y, z, wheel-hinge y, z at q = 0, axis sign) and
     the suspension roll, rate of the readout (bench/plant/geometry.py suspension_roll) */
  double arm_geo[20];
  double susp_roll[2];
  double p_off; /* brake pressure at or below which the pads carry no torque, Pa */
} SuvTyre;

/* Horizontal (normal to gravity) distance from the whole-vehicle CG to the plane through
   the contact points a, b of one side and the gravity direction, positive inboard (toward
   the other side's contacts o1, o2). Negative: the static righting moment has changed sign. */
static double tip_margin(const double* a, const double* b, const double* o1, const double* o2,
                         const double* com, const double* g) {
  double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  double n[3] = {u[1] * g[2] - u[2] * g[1], u[2] * g[0] - u[0] * g[2], u[0] * g[1] - u[1] * g[0]};
  double nn = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  if (!(nn > 0.0)) return 0.0;
  double side = 0.0, m = 0.0;
  for (int k = 0; k < 3; k++) {
    side += n[k] * (0.5 * (o1[k] + o2[k]) - a[k]);
    m += n[k] * (com[k] - a[k]);
  }
  return (side < 0.0 ? -m : m) / nn;
}

static void tyre_step(mjModel* m, mjData* d, SuvTyre* c) {
  const double* com = d->subtree_com + 3 * c->chassis;
  for (int i = 0; i < 4; i++) {
    const double* xpos = d->xpos + 3 * c->wheel_b[i];
    const double* R = d->xmat + 9 * c->carrier_b[i];
    const double* cv = d->cvel + 6 * c->wheel_b[i];
    double fz = d->sensordata[c->touch_adr[i]];
    double rx = xpos[0] - com[0], ry = xpos[1] - com[1], rz = xpos[2] - com[2];
    double vxw = cv[3] + cv[1] * rz - cv[2] * ry;
    double vyw = cv[4] + cv[2] * rx - cv[0] * rz;
    double hx = R[0], hy = R[3];
    double inv = 1.0 / sqrt(hx * hx + hy * hy);
    hx *= inv;
    hy *= inv;
    /* forces act at, and slip is taken at, the lowest point of the tyre ellipsoid (semi-axes r, half width, r) */
    double a2 = c->r * c->r, b2 = c->half_width * c->half_width;
    double du0 = a2 * R[6], du1 = b2 * R[7], du2 = a2 * R[8];
    double sq = sqrt(R[6] * du0 + R[7] * du1 + R[8] * du2);
    double offx = -(R[0] * du0 + R[1] * du1 + R[2] * du2) / sq;
    double offy = -(R[3] * du0 + R[4] * du1 + R[5] * du2) / sq;
    double omega = cv[0] * R[1] + cv[1] * R[4] + cv[2] * R[7];
    /* slip velocity at the contact point: the carrier's (non-spinning) motion */
    double wcx = cv[0] - omega * R[1], wcy = cv[1] - omega * R[4], wcz = cv[2] - omega * R[7];
    vxw += -wcy * sq - wcz * offy;
    vyw += wcz * offx + wcx * sq;
    double vx = vxw * hx + vyw * hy;
    double vy = vyw * hx - vxw * hy;
    double den = fmax(fabs(vx), c->vmin);
    double kappa = (omega * c->r - vx) / den;
    double alpha = atan(vy / den);
    fz = fmax(fz, 0.0);
    double fz_meas = fz;
    /* no tyre force once the wheel plane is more than 60 deg from upright */
    if (!(fabs(R[7]) < 0.86602540378443865)) fz = 0.0;
    /* Tyres.forces */
    double dfz = fz * c->inv_fz0[i] - 1.0;
    double dd = c->mu * c->muyx * fz * fmax(1.0 + c->dmu * dfz, 0.5) + 1e-9;
    double ddx = c->mu * fz * fmax(1.0 + c->dmu_x * dfz, 0.5) + 1e-9;
    double c_alpha = c->ca_scale[i] * fmax(sin(c->ky4 * atan(fz * c->inv_a4fz0[i])), 0.0);
    double kx = fz * fmax(c->c_kappa + c->kx2 * dfz, 0.0);
    if (c->kx3 != 0.0) kx *= exp(c->kx3 * dfz);
    double by = c_alpha / (c->cy * dd);
    double bxk = kx / (c->cx * ddx);
    double ya = by * alpha, xk = bxk * kappa;
    double ey = fmin(c->ey + c->ey2 * dfz, 1.0);
    double fy0 = -dd * sin(c->cy * atan(ya - ey * (ya - atan(ya))));
    double ex = fmin(c->ex + c->ex2 * dfz, 1.0);
    double zx = ex == 0.0 ? xk : xk - ex * (xk - atan(xk));
    double atx = atan(zx);
    double fx0 = ddx * sin(c->cx * atx);
    double slope = ddx * c->cx * bxk * cos(c->cx * atx) * (1.0 - ex * xk * xk / (1.0 + xk * xk)) /
                   (1.0 + zx * zx);
    /* cos(atan(x)) = 1 / sqrt(1 + x^2) */
    double bk = c->rbx2 * kappa, ba = c->rby2 * alpha;
    double xa = c->rbx1 / sqrt(1.0 + bk * bk) * alpha;
    double exa = fmin(c->rex1 + c->rex2 * dfz, 1.0);
    if (exa != 0.0) xa -= exa * (xa - atan(xa));
    double yk = c->rby1 / sqrt(1.0 + ba * ba) * kappa;
    double eyk = fmin(c->rey1 + c->rey2 * dfz, 1.0);
    if (eyk != 0.0) yk -= eyk * (yk - atan(yk));
    double g_xa = fmax(cos(c->cxa * atan(xa)), 0.0);
    double g_yk = fmax(cos(c->cyk * atan(yk)), 0.0);
    double fx = fx0 * g_xa, fy = fy0 * g_yk;
    slope = fmax(slope * g_xa, 0.0);
    double* f = d->xfrc_applied + 6 * c->wheel_b[i];
    double Fx = fx * hx - fy * hy, Fy = fx * hy + fy * hx;
    f[0] = Fx;
    f[1] = Fy;
    f[2] = 0.0;
    f[3] = sq * Fy;
    f[4] = -sq * Fx;
    f[5] = offx * Fy - offy * Fx;
    int dof = c->spin_dof[i];
    double damp = sq * c->r * slope / den;
    m->dof_damping[dof] = damp;
    d->qfrc_applied[dof] = damp * d->qvel[dof];
    /* brake torque K_B P as the spin joint's friction loss; none (no constraint row) once the
       lagged pressure is at or below p_off, the released brake */
    double p_brake = d->act[c->brake_actadr[i]];
    m->dof_frictionloss[dof] = p_brake > c->p_off ? c->kb * p_brake : 0.0;
    c->fz[i] = fz_meas;
    c->fx[i] = fx;
    c->fy[i] = fy;
    c->kappa[i] = kappa;
    c->alpha[i] = alpha;
    c->lift[i] = fmax(xpos[2] - sq, 0.0);
    double* cp = c->contact + 3 * i;
    cp[0] = xpos[0] + offx;
    cp[1] = xpos[1] + offy;
    cp[2] = xpos[2] - sq;
    /* progressive bump / rebound stops: F = k1 p + k3 p^3 at the wheel beyond the free travel */
    double z = d->qpos[c->susp_qpos[i]] * c->arm;
    double pb = fmax(z - c->bump[0], 0.0), pr = fmax(-z - c->rebound[0], 0.0);
    double fs = pb * (c->bump[2] + c->bump[3] * pb * pb) - pr * (c->rebound[2] + c->rebound[3] * pr * pr);
    c->stop[i] = fs;
    d->qfrc_applied[c->susp_dof[i]] = -c->arm * fs;
  }
  const double* g = m->opt.gravity;
  const double* cp = c->contact;
  c->margin[0] = tip_margin(cp + 0, cp + 6, cp + 3, cp + 9, com, g);
  c->margin[1] = tip_margin(cp + 3, cp + 9, cp + 0, cp + 6, com, g);
}

void suv_tyre_step(mjModel* m, mjData* d, SuvTyre* c) { tyre_step(m, d, c); }

/* Roll of the sprung mass relative to the axles and its rate, from the current swing-arm
   angles and rates (a port of geometry.suspension_roll), into c->susp_roll. */
void suv_suspension_roll(mjData* d, SuvTyre* c) {
  double y[4], z[4], vy[4], vz[4];
  for (int i = 0; i < 4; i++) {
    const double* g = c->arm_geo + 5 * i;
    double s = g[4], q = d->qpos[c->susp_qpos[i]], qd = d->qvel[c->susp_dof[i]];
    double co = cos(s * q), sn = sin(s * q);
    double dy = g[2] * co - g[3] * sn, dz = g[2] * sn + g[3] * co;
    y[i] = g[0] + dy;
    z[i] = g[1] + dz;
    vy[i] = -s * qd * dz;
    vz[i] = s * qd * dy;
  }
  double phi = 0.0, rate = 0.0;
  for (int a = 0; a < 4; a += 2) {
    double dy = y[a] - y[a + 1], dz = z[a] - z[a + 1];
    double dvy = vy[a] - vy[a + 1], dvz = vz[a] - vz[a + 1];
    phi -= 0.5 * atan2(dz, dy);
    rate -= 0.5 * (dy * dvz - dz * dvy) / (dy * dy + dz * dz);
  }
  c->susp_roll[0] = phi;
  c->susp_roll[1] = rate;
}

void suv_step(mjModel* m, mjData* d, SuvTyre* c, int n) {
  for (int k = 0; k < n; k++) {
    mj_step(m, d);
    tyre_step(m, d, c);
  }
}

/* One step of the state estimator's Kalman filter, the same arithmetic as the
   NumPy path of controllers/estimator.py StateEstimator.step (up to the order
   of the sums): 7 states, 4 inputs, 3 measurements, row-major arrays.
   predict: x = Ad x + Bd u, P = Ad P Ad' + Q; update (a fresh sample):
   S = H P H' + diag(r), K = P H' S^-1 (3x3 inverse by cofactors),
   x += K (y - H x), P -= K (P H')'; sym: P = (P + P') / 2 afterwards.
   x and P are updated in place. */
#define KF_N 7
void est_kalman_step(double* x, double* P, const double* Ad, const double* Bd, const double* Q,
                     const double* H, double u0, double u1, double u2, double u3, double y0,
                     double y1, double y2, double r0, double r1, double r2, int predict,
                     int update, int sym) {
  const int n = KF_N;
  double T[KF_N * KF_N], PHt[KF_N * 3], K[KF_N * 3], xn[KF_N];
  if (predict) {
    const double u[4] = {u0, u1, u2, u3};
    for (int i = 0; i < n; i++) {
      double s = 0.0, b = 0.0;
      for (int k = 0; k < n; k++) s += Ad[i * n + k] * x[k];
      for (int k = 0; k < 4; k++) b += Bd[i * 4 + k] * u[k];
      xn[i] = s + b;
    }
    for (int i = 0; i < n; i++) x[i] = xn[i];
    for (int i = 0; i < n; i++)
      for (int j = 0; j < n; j++) {
        double s = 0.0;
        for (int k = 0; k < n; k++) s += Ad[i * n + k] * P[k * n + j];
        T[i * n + j] = s;
      }
    for (int i = 0; i < n; i++)
      for (int j = 0; j < n; j++) {
        double s = 0.0;
        for (int k = 0; k < n; k++) s += T[i * n + k] * Ad[j * n + k];
        P[i * n + j] = s + Q[i * n + j];
      }
  }
  if (!update) return;
  for (int i = 0; i < n; i++)
    for (int m = 0; m < 3; m++) {
      double s = 0.0;
      for (int k = 0; k < n; k++) s += P[i * n + k] * H[m * n + k];
      PHt[i * 3 + m] = s;
    }
  double S[9];
  for (int m = 0; m < 3; m++)
    for (int q = 0; q < 3; q++) {
      double s = 0.0;
      for (int k = 0; k < n; k++) s += H[m * n + k] * PHt[k * 3 + q];
      S[m * 3 + q] = s;
    }
  S[0] += r0;
  S[4] += r1;
  S[8] += r2;
  double a = S[0], b = S[1], c = S[2], e = S[3], f = S[4], g = S[5], h = S[6], ii = S[7],
         j = S[8];
  double A0 = f * j - g * ii, A1 = g * h - e * j, A2 = e * ii - f * h;
  double det = a * A0 + b * A1 + c * A2;
  double Si[9] = {A0 / det, (c * ii - b * j) / det, (b * g - c * f) / det,
                  A1 / det, (a * j - c * h) / det, (c * e - a * g) / det,
                  A2 / det, (b * h - a * ii) / det, (a * f - b * e) / det};
  for (int i = 0; i < n; i++)
    for (int q = 0; q < 3; q++) {
      double s = 0.0;
      for (int m = 0; m < 3; m++) s += PHt[i * 3 + m] * Si[m * 3 + q];
      K[i * 3 + q] = s;
    }
  const double y[3] = {y0, y1, y2};
  double nu[3];
  for (int m = 0; m < 3; m++) {
    double s = 0.0;
    for (int k = 0; k < n; k++) s += H[m * n + k] * x[k];
    nu[m] = y[m] - s;
  }
  for (int i = 0; i < n; i++) x[i] += K[i * 3] * nu[0] + K[i * 3 + 1] * nu[1] + K[i * 3 + 2] * nu[2];
  for (int i = 0; i < n; i++)
    for (int jj = 0; jj < n; jj++)
      P[i * n + jj] -= K[i * 3] * PHt[jj * 3] + K[i * 3 + 1] * PHt[jj * 3 + 1] +
                       K[i * 3 + 2] * PHt[jj * 3 + 2];
  if (sym)
    for (int i = 0; i < n; i++)
      for (int jj = i + 1; jj < n; jj++) {
        double v = 0.5 * (P[i * n + jj] + P[jj * n + i]);
        P[i * n + jj] = P[jj * n + i] = v;
      }
}

/* The whole sensing pipeline of one control step, a port of the Python reference
   (controllers/observer.py Observer.__call__ and what it calls:
   controllers/sensing.py _ToneWheel and _Bank, controllers/estimator.py
   SpeedEstimator and StateEstimator._kernel_step), the same operations in the same
   order so that the two give bit-identical results (tests/observer_native_test.py):
   Python's round() is half to even, here nearbyint in the default rounding mode; the
   library is built with -ffp-contract=off (no fused multiply-adds); Python's
   min(a, b) / max(a, b) are written out as the comparisons they are (NaN handling).
   The random draws stay in NumPy: the bench hands blocks of noise and bias (one row
   per step, one column per channel, as _Bank draws them) in `noise`, `bias`.
   Channels (OBS_NCH): yaw gyro, roll gyro, lateral and longitudinal accelerometers,
   handwheel, four wheel speeds. */
#define OBS_NCH 9
#define OBS_HMAX 64
#define OBS_NIN 19
#define OBS_NOUT 38

typedef struct {
  /* constants */
  int M;                                  /* rows of the delay line (<= OBS_HMAX) */
  int age_a[OBS_NCH], age_b[OBS_NCH];     /* age of the sample read and of the one before */
  int tone;                               /* wheel speeds through the tone wheels */
  int filter;                             /* run the Kalman filter (state feedback) */
  int block;                              /* rows of the noise / bias blocks */
  int n_models;                           /* entries of the model table */
  double frac[OBS_NCH], res[OBS_NCH], fs[OBS_NCH];
  double g, ratio, pitch, timeout, radius, lf, dt, k_speed, a_brake, a_susp, yaw_gain, roll_gain;
  double xs[4], ys[4];
  double r0, r1, pseudo0, pseudo1, vx_min, vx_bin;
  const double* noise;
  const double* bias;
  double* x;
  double* P;
  const double* Q;
  const double* const* models;            /* per speed bin: Ad 49, Bd 28, H 21, D_a 3 (or 0) */
  /* state */
  int k, primed, started, n, head;         /* noise row, delay line filled, filter
                                              started, its updates, newest row */
  double hist[OBS_HMAX * OBS_NCH];
  double tw_theta[4], tw_t[4], tw_w[4], tw_edge[4], tw_t_edge[4], tw_ref_edge[4];
  double tw_ref_t[4], tw_value[4];
  double speed, m_yaw, m_roll, am_prev;
  double sensed[OBS_NCH];
  /* this step: in = t, yaw rate, roll, roll rate, a_y, steer, a_x, wheel speeds (4), and
     the last step's commands: brake pressures (4) and suspension forces (4); out = the 21
     trace columns (controllers/observer.py SIGNALS), then vx, vy, r, phi, phi_dot, a_y,
     steer, a_x reading, a_y reading, the wheel speeds (4) and the slip ratios (4) of the
     controller's Measurement */
  double in[OBS_NIN];
  double out[OBS_NOUT];
} ObsState;

static double tone_wheel(ObsState* s, int i, double t, double omega) {
  if (isnan(s->tw_t[i])) {
    s->tw_t[i] = t;
    s->tw_w[i] = omega;
    s->tw_theta[i] = 0.0;
    s->tw_t_edge[i] = s->tw_ref_t[i] = t;
    s->tw_value[i] = fabs(omega);
    return s->tw_value[i];
  }
  double dt = t - s->tw_t[i];
  double th0 = s->tw_theta[i];
  double th1 = th0 + 0.5 * (s->tw_w[i] + omega) * dt;
  s->tw_theta[i] = th1;
  s->tw_t[i] = t;
  s->tw_w[i] = omega;
  double e1 = floor(fabs(th1) / s->pitch);
  if (e1 > s->tw_edge[i]) {
    double a0 = fabs(th0), a1 = fabs(th1);
    double te = a1 > a0 ? t - dt + (e1 * s->pitch - a0) / (a1 - a0) * dt : t;
    if (te > s->tw_ref_t[i]) s->tw_value[i] = (e1 - s->tw_ref_edge[i]) * s->pitch / (te - s->tw_ref_t[i]);
    s->tw_edge[i] = e1;
    s->tw_t_edge[i] = te;
    s->tw_ref_edge[i] = e1;
    s->tw_ref_t[i] = te;
  } else {
    double since = t - s->tw_t_edge[i];
    if (since > s->timeout) {
      s->tw_value[i] = 0.0;
    } else if (since > 0) {
      double v = s->pitch / since;
      if (v < s->tw_value[i]) s->tw_value[i] = v; /* min(value, v) */
    }
  }
  return s->tw_value[i];
}

/* One control step: the sensing and the speed estimate, then the filter and the outputs
   (obs_filter_and_out). Returns 0 when done; 1 when the filter's model for this speed bin
   is not in the table yet (the caller adds it and calls obs_resume, which does the rest);
   2, having done nothing, when the noise block is used up (the caller draws the next and
   steps again); 3, having done nothing, for a wheel speed that is not finite under the
   tone wheels. */
static int obs_filter_and_out(ObsState* s);

int obs_step(ObsState* s) {
  if (s->k >= s->block) return 2; /* the noise block is used up: draw the next, call again */
  const double* in = s->in;
  if (s->tone) /* (the Python tone wheel raises on these: it cannot count the edges) */
    for (int i = 0; i < 4; i++)
      if (!isfinite(in[7 + i])) return 3;
  double t = in[0], phi = in[2];
  double c = cos(phi), sn = sin(phi);
  double truth[OBS_NCH];
  truth[0] = in[1] * c;
  truth[1] = in[3];
  truth[2] = in[4] * c + s->g * sn;
  truth[3] = in[6];
  truth[4] = in[5] * s->ratio;
  for (int i = 0; i < 4; i++) truth[5 + i] = s->tone ? tone_wheel(s, i, t, in[7 + i]) : in[7 + i];
  /* the delay line: the newest row at head, age a at (head - a) mod M */
  const int M = s->M;
  if (!s->primed) {
    for (int r = 0; r < M; r++)
      for (int j = 0; j < OBS_NCH; j++) s->hist[r * OBS_NCH + j] = truth[j];
    s->primed = 1;
    s->head = M - 1;
  } else {
    s->head = (s->head + 1) % M;
    for (int j = 0; j < OBS_NCH; j++) s->hist[s->head * OBS_NCH + j] = truth[j];
  }
  const double* nz = s->noise + s->k * OBS_NCH;
  const double* bs = s->bias + s->k * OBS_NCH;
  s->k++;
  double* rd = s->sensed;
  for (int j = 0; j < OBS_NCH; j++) {
    double v = s->hist[((s->head - s->age_a[j] + M) % M) * OBS_NCH + j];
    if (s->frac[j] != 0.0) v += s->frac[j] * (s->hist[((s->head - s->age_b[j] + M) % M) * OBS_NCH + j] - v);
    v = v + nz[j];
    v = v + bs[j];
    double res = s->res[j];
    if (res > 0 && v - v == 0) {
      double q = nearbyint(v / res);
      v = q != 0.0 ? q * res : copysign(0.0, v);
    }
    double fs = s->fs[j];
    rd[j] = v > fs ? fs : (v < -fs ? -fs : v);
  }
  /* the actuators' lags over the step just ended, on the moments the last commands
     realise once settled (Observer.commanded) */
  double cmd_yaw = s->yaw_gain * (in[11] - in[12] + in[13] - in[14]);
  double cmd_roll = s->roll_gain * (in[15] - in[16] + in[17] - in[18]);
  s->m_yaw = s->a_brake * s->m_yaw + (1.0 - s->a_brake) * cmd_yaw;
  s->m_roll = s->a_susp * s->m_roll + (1.0 - s->a_susp) * cmd_roll;
  /* speed from the wheel speeds (SpeedEstimator) */
  double steer = rd[4] / s->ratio, yaw = rd[0], ax = rd[3];
  double vy_prev = s->filter ? s->x[0] : 0.0;
  double cd = cos(steer), sd = sin(steer);
  double best = -INFINITY;
  for (int i = 0; i < 4; i++) {
    double v = rd[5 + i] * s->radius;
    if (i < 2) v = (v - (vy_prev + s->lf * yaw) * sd) / (0.5 > cd ? 0.5 : cd);
    v += yaw * s->ys[i];
    best = v > best ? v : best;
  }
  if (isnan(s->speed)) {
    s->speed = best;
  } else {
    int fin = isfinite(ax);
    double pred = s->speed + (fin ? ax * s->dt : 0.0);
    s->speed = best >= pred ? best : pred + s->k_speed * (best - pred);
    if (!fin) s->speed = best;
  }
  double* o = s->out;
  for (int j = 0; j < OBS_NCH; j++) o[j] = rd[j];
  o[9] = s->speed;
  return obs_filter_and_out(s);
}

int obs_resume(ObsState* s) { return obs_filter_and_out(s); }

static int obs_filter_and_out(ObsState* s) {
  const double* rd = s->sensed;
  double* o = s->out;
  double vx = o[9], steer = rd[4] / s->ratio;
  double vy, r, p, phi, vy0;
  if (s->filter) {
    double m = s->vx_min > vx ? s->vx_min : vx; /* max(vx, VX_MIN) */
    double q = nearbyint(m / s->vx_bin);
    if (!(q >= 0.0 && q < (double)s->n_models) || s->models[(int)q] == 0) return 1;
    const double* md = s->models[(int)q];
    const double *Ad = md, *Bd = md + 49, *H = md + 77, *da = md + 98;
    double d = steer, my = s->m_yaw, mr = s->m_roll;
    double am = rd[2];
    if (am != am) am = 0.0;
    double* x = s->x;
    double ph = x[3];
    double cp = cos(ph);
    double c = 0.5 > cp ? 0.5 : cp;
    am = (am - s->g * sin(ph)) / c + s->g * ph;
    int started = s->started;
    s->started = 1;
    double a_mean = started ? 0.5 * (s->am_prev + am) : 0.0;
    s->am_prev = am;
    double pm = am - (da[0] * d + da[1] * my + da[2] * mr);
    double y0 = rd[0] / c, y1 = rd[1];
    int fresh = y0 == y0 && y1 == y1;
    int sym = 0;
    if (fresh) {
      s->n++;
      sym = s->n % 16 == 0;
    }
    double sp = s->pseudo0 + s->pseudo1 * fabs(am);
    est_kalman_step(x, s->P, Ad, Bd, s->Q, H, a_mean, d, my, mr, y0, y1, pm, s->r0, s->r1,
                    sp * sp, started, fresh, sym);
    const double* P = s->P;
    for (int i = 0; i < 4; i++) o[10 + i] = x[i];
    o[14] = sqrt(fabs(P[0]));
    o[15] = sqrt(fabs(P[8]));
    o[16] = sqrt(fabs(P[16]));
    o[17] = sqrt(fabs(P[24]));
    for (int i = 0; i < 3; i++) o[18 + i] = x[4 + i];
    vy = x[0];
    r = x[1];
    p = x[2];
    phi = x[3];
    vy0 = vy == vy ? vy : 0.0;
  } else {
    vy = NAN;
    r = rd[0];
    p = rd[1];
    phi = NAN;
    vy0 = 0.0;
    for (int i = 10; i < 21; i++) o[i] = NAN;
  }
  double sd = sin(steer), cd = cos(steer);
  double R = s->radius;
  for (int i = 0; i < 4; i++) {
    double vxi = vx - r * s->ys[i];
    double vl = i < 2 ? vxi * cd + (vy0 + r * s->xs[i]) * sd : vxi;
    double den = fabs(vl);
    o[34 + i] = (rd[5 + i] * R - vl) / (0.5 > den ? 0.5 : den);
  }
  double am = rd[2];
  o[21] = vx;
  o[22] = vy;
  o[23] = r;
  o[24] = phi;
  o[25] = p;
  o[26] = phi != phi ? am : (am - s->g * sin(phi)) / cos(phi);
  o[27] = steer;
  o[28] = rd[3];
  o[29] = am;
  for (int i = 0; i < 4; i++) o[30 + i] = rd[5 + i];
  return 0;
}

/* ---- The rsc controller's whole control step (controllers/compiled_rsc.py) ------------
   A port of what controllers/runtime.py ClosedLoop.__call__ does for rsc (its
   brake_demands branch): controllers/rsc.py RollStabilityControl.brake_demands with
   controllers/runtime.py ReferenceYaw.step and .gain, the yaw moment of the demands, and
   controllers/abs.py ABS.modulate (its idle steps' lazy decay of the estimates done at
   once: the same multiplications in the same order). The same operations in the same
   order as the Python (built with -ffp-contract=off), so the two give bit-identical
   results (tests/rsc_native_test.py): Python's conditional min / max forms are written
   as the same comparisons (ties and NaNs), vx**2 is vx * vx (CPython's float power calls
   the C pow(), correctly rounded for a square), the exp() constants come from Python. */
typedef struct {
  /* constants (from the Python objects) */
  int has_limit, has_abs;
  double ry_a, ry_c0, ry_c1;               /* ReferenceYaw._a, _c0, _c1 */
  double kr_num, kr_den0, kr_m, kr_us;     /* ReferenceYaw K_r's vx-free parts */
  double limit;                            /* mu g of the reference bound */
  double c_ay, c_phi, t_p, on, full, off;  /* risk index and its thresholds */
  double e_db, k_esc, kp, drop, p_max;     /* ESC, release rate, full pressure */
  double kb;                               /* ClosedLoop._kb: Pa -> N m of yaw */
  double abs_a, step_up, lo, hi, rel, tp, inv_dt, v_min; /* ABS._consts */
  /* state: RollStabilityControl, ReferenceYaw, ABS */
  long long activations, active_steps;
  int stage, outer, idle;
  int phase[4], active[4], dumped[4];
  double index, value, v_prev, pf, pr;
  double p_est[4], last_cmd[4], b_prev[4];
  /* this step: in = vx, steer, yaw rate, roll, roll rate, a_y, slip ratios (4);
     out = brake pressure commands (4), M_yaw of the demands, r_d */
  double in[10];
  double out[6];
} RscState;

static void rsc_abs(RscState* s, const double* demand, const double* slip, double vx,
                    double* out) {
  if (s->idle && !(demand[0] != 0.0 || demand[1] != 0.0 || demand[2] != 0.0 ||
                   demand[3] != 0.0)) { /* every demand +-0: off, as the last step */
    for (int i = 0; i < 4; i++) {
      s->p_est[i] = s->p_est[i] * s->abs_a; /* the idle decay (ABS._catch_up) */
      s->last_cmd[i] = demand[i];
      out[i] = demand[i];
    }
    return;
  }
  int fast = vx >= s->v_min;
  int idle = 1;
  for (int i = 0; i < 4; i++) {
    double dem = demand[i];
    double last = s->last_cmd[i];
    double p = last + (s->p_est[i] - last) * s->abs_a;
    s->p_est[i] = p;
    if (dem <= 0.0 || !fast) {
      s->last_cmd[i] = dem < 0.0 ? 0.0 : dem;
      s->phase[i] = 0;
      s->dumped[i] = s->active[i] = 0;
      s->b_prev[i] = NAN;
      if (idle && s->last_cmd[i] != 0.0) idle = 0;
      continue;
    }
    idle = 0;
    double b = -slip[i];
    double bp = s->b_prev[i];
    double rate = bp != bp ? 0.0 : (b - bp) * s->inv_dt;
    s->b_prev[i] = b;
    double bx = b + s->tp * rate;
    int ph;
    if (s->phase[i] == 2)
      ph = (b >= s->rel && bx >= s->rel) ? 2 : 1;
    else if (b > s->hi || bx > s->hi)
      ph = 2;
    else if (bx < s->lo && b < s->lo)
      ph = 0;
    else
      ph = 1;
    double cmd;
    if (ph == 2) {
      cmd = 0.0;
      s->dumped[i] = s->active[i] = 1;
    } else {
      if (ph == 1)
        cmd = dem < p ? dem : p;
      else if (!s->dumped[i])
        cmd = dem;
      else {
        cmd = p + s->step_up;
        if (dem < cmd) cmd = dem;
      }
      s->active[i] = s->dumped[i] || ph != 0;
    }
    s->phase[i] = ph;
    s->last_cmd[i] = cmd;
  }
  s->idle = idle;
  for (int i = 0; i < 4; i++) out[i] = s->last_cmd[i];
}

/* One control step. Returns 0 when done; 1, having changed nothing, when K_r's
   denominator is not > 0 (past the critical speed, or a NaN speed): the caller runs the
   Python step, whose reference_yaw_gain raises or gives the value. */
int rsc_step(RscState* s) {
  const double* in = s->in;
  double vx = in[0], steer = in[1], yaw_rate = in[2];
  /* ReferenceYaw.gain and .step */
  double k = 0.0;
  if (!(vx <= 0.1)) {
    double den = s->kr_den0 + s->kr_m * (vx * vx) * s->kr_us;
    if (!(den > 0)) return 1;
    k = s->kr_num * vx / den;
  }
  double v = k * steer;
  double r = isnan(s->v_prev) ? v : s->ry_a * s->value + s->ry_c0 * s->v_prev + s->ry_c1 * v;
  if (s->has_limit) {
    double cap = s->limit / (1.0 > vx ? 1.0 : vx);
    r = -cap > r ? -cap : r;
    r = cap < r ? cap : r;
  }
  s->value = r;
  s->v_prev = v;
  double rd = r;
  /* roll stability: the risk index with the roll rate's lead */
  double phi = in[3] + s->t_p * in[4];
  double idx = -(s->c_ay * in[5] + s->c_phi * phi);
  s->index = idx;
  double a = fabs(idx);
  int side = idx < 0 ? 1 : -1;
  int stage = s->stage, outer = s->outer;
  if (a >= s->on && (stage == 0 || side != outer)) {
    if (stage == 0) s->activations++;
    stage = 1;
    outer = side;
  }
  if (stage >= 1 && side == outer) {
    if (a >= s->full)
      stage = 2;
    else if (stage == 2 && a < s->on)
      stage = 1;
  }
  if (stage == 1 && (a < s->off || side != outer)) stage = 0;
  s->stage = stage;
  s->outer = outer;
  double pf = s->pf, pr = s->pr, drop = s->drop, p_max = s->p_max;
  if (stage >= 1) {
    double x = pr - drop;
    pf = p_max;
    pr = stage == 2 ? p_max : (0.0 > x ? 0.0 : x);
  } else {
    double x = pf - drop, y = pr - drop;
    pf = 0.0 > x ? 0.0 : x;
    pr = 0.0 > y ? 0.0 : y;
  }
  s->pf = pf;
  s->pr = pr;
  double p[4] = {0.0, 0.0, 0.0, 0.0};
  int braking = pf > 0.0 || pr > 0.0;
  if (braking) {
    s->active_steps++;
    if (outer > 0) {
      p[1] = pf;
      p[3] = pr;
    } else {
      p[0] = pf;
      p[2] = pr;
    }
  }
  /* ESC yaw control: one wheel, outside the dead band */
  if (rd == rd) {
    double e = rd - yaw_rate;
    double ex = fabs(e) - s->e_db;
    if (ex > 0.0 && vx > 1.0) {
      double m = s->k_esc * ex * (e > 0 ? 1.0 : -1.0);
      int left = m > 0;
      int front = m * yaw_rate < 0.0;
      int i = front ? (left ? 0 : 1) : (left ? 2 : 3);
      int wheel_side = left ? -1 : 1;
      if (!((stage >= 1 || braking) && wheel_side != outer)) {
        double q = s->kp * fabs(m);
        q = p_max < q ? p_max : q;
        if (q > p[i]) p[i] = q;
      }
    }
  }
  /* ClosedLoop: the yaw moment of the demands, then the ABS */
  s->out[4] = s->kb * (p[0] + p[2] - p[1] - p[3]);
  s->out[5] = rd;
  if (s->has_abs)
    rsc_abs(s, p, in + 6, vx, s->out);
  else
    for (int i = 0; i < 4; i++) s->out[i] = p[i];
  return 0;
}

/* sizeof(RscState), against which bench/plant/native.py checks its ctypes mirror */
int rsc_state_size(void) { return (int)sizeof(RscState); }
