/* spflow engine: small 3-vector and quaternion helpers. */
#ifndef SPFLOW_VEC_H
#define SPFLOW_VEC_H

static inline void sp__cross(const double a[3], const double b[3], double c[3]) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

/* dq/dt = 1/2 (0, W) o q for a space-frame angular velocity W. */
static inline void sp__qdot(const double q[4], const double w[3], double dq[4]) {
  dq[0] = -0.5 * (w[0] * q[1] + w[1] * q[2] + w[2] * q[3]);
  dq[1] = 0.5 * (q[0] * w[0] + w[1] * q[3] - w[2] * q[2]);
  dq[2] = 0.5 * (q[0] * w[1] + w[2] * q[1] - w[0] * q[3]);
  dq[3] = 0.5 * (q[0] * w[2] + w[0] * q[2] - w[1] * q[1]);
}

#endif
