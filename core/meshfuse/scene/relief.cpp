// Relief patch queries. Both rest on the bounds of reliefBounds(): A >= |h|, G >= |grad h| and
// K >= ||Hess h|| over the whole plane (h is C2 everywhere: zero, with zero slope and
// curvature, outside the patch).
//
// Ray crossing. Along the ray, g(t) = w(t) - h(u(t), v(t)) changes sign where the ray crosses the
// surface; |g'| <= L = |dw| + |d_uv| G and |g''| <= M = |d_uv|^2 K. From a point where g != 0,
// no crossing can lie within |g| / L (a Lipschitz step, as in sphere tracing), so stepping by
// it never skips the first crossing, even where the ray passes a fine bump. Stepping alone
// converges only linearly near a crossing, so as soon as g'^2 > 2 M |g| (with g' heading for
// zero), g' cannot change sign within 2 |g / g'|, and g has exactly one root there: from then on
// Newton's method in that bracket (bisection when a step leaves it) converges quadratically.
// A ray that only touches the surface tangentially (the Lipschitz steps shrink to nothing) is
// reported as a hit where it touches. The search is confined to the patch's slab
// [u0, u1] x [v0, v1] x [-A, A].
//
// Closest point. D(u, v) = |p - S(u, v)|^2 has many local minima once p is farther from the
// surface than its smallest radius of curvature (millimetres here), so a local descent from the
// projection is not enough. Best-first branch and bound over square cells of the (u, v) patch,
// with two lower bounds per cell - the distance from p to a box that must contain the cell's
// piece of surface (its height spread from a second-order Taylor bound), and a second-order
// Taylor bound of D itself with a bound on D's Hessian - prunes everything that cannot hold a
// point closer than the best found so far. Cells that survive down to a fraction of the smallest
// wavelength are finished by a projected Newton descent, which converges to machine precision
// inside such a small basin. The search starts from a descent from the projection, whose value
// limits the region to look at.
#include "meshfuse/scene/relief.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <numbers>

namespace meshfuse {

namespace {

struct Smooth {
  double s, ds, dds;
};

// Smootherstep S(x) = 6x^5 - 15x^4 + 10x^3 on [0, 1], 0 below, 1 above, with derivatives.
inline Smooth smootherstep(double x) {
  if (x <= 0) return {0, 0, 0};
  if (x >= 1) return {1, 0, 0};
  const double x2 = x * x;
  return {x2 * x * (x * (6 * x - 15) + 10), 30 * x2 * (1 - x) * (1 - x),
          60 * x * (1 - x) * (1 - 2 * x)};
}

// The border ramp along one axis: S((x - lo) / m) S((hi - x) / m) and its derivatives in x.
inline Smooth ramp(double x, double lo, double hi, double inv_m) {
  const Smooth a = smootherstep((x - lo) * inv_m), b = smootherstep((hi - x) * inv_m);
  return {a.s * b.s, (a.ds * b.s - a.s * b.ds) * inv_m,
          (a.dds * b.s - 2 * a.ds * b.ds + a.s * b.dds) * inv_m * inv_m};
}

bool clipSlab(double o, double d, double lo, double hi, double& t0, double& t1) {
  if (d == 0) return o >= lo && o <= hi;
  double a = (lo - o) / d, b = (hi - o) / d;
  if (a > b) std::swap(a, b);
  t0 = std::max(t0, a);
  t1 = std::min(t1, b);
  return t0 <= t1;
}

}  // namespace

WallFrame wallFrame(const RoomDescription& room, WallSide side) {
  WallFrame f;
  switch (side) {
    case WallSide::kSouth: f = {1, 0, 0.0, 1.0}; break;
    case WallSide::kNorth: f = {1, 0, room.width, -1.0}; break;
    case WallSide::kWest: f = {0, 1, 0.0, 1.0}; break;
    case WallSide::kEast: f = {0, 1, room.length, -1.0}; break;
  }
  return f;
}

ReliefField::ReliefField(const ReliefDescription& relief)
    : desc_(relief), bounds_(reliefBounds(relief)) {
  uc_ = 0.5 * (relief.u0 + relief.u1);
  vc_ = 0.5 * (relief.v0 + relief.v1);
  inv_margin_ = 1.0 / relief.margin;
  double k_max = 0;
  for (const auto& w : relief.waves) {
    if (w.amplitude == 0) continue;
    amp_.push_back(w.amplitude);
    ku_.push_back(w.ku);
    kv_.push_back(w.kv);
    phase_.push_back(w.phase);
    k_max = std::max(k_max, std::hypot(w.ku, w.kv));
  }
  // Leaves of the closest-point search: small against the smallest wavelength (and the
  // margin), so a leaf lies well inside one basin of D.
  const double feature = std::min(k_max > 0 ? 2 * std::numbers::pi / k_max : 1.0, relief.margin);
  leaf_half_size_ = std::clamp(0.025 * feature, 1e-6, 1e-3);
}

ReliefField::Height ReliefField::height(double u, double v) const {
  const Smooth ru = ramp(u, desc_.u0, desc_.u1, inv_margin_);
  const Smooth rv = ramp(v, desc_.v0, desc_.v1, inv_margin_);
  const double w = ru.s * rv.s;
  if (w == 0) return {0, 0, 0};
  double f = 0, fu = 0, fv = 0;
  const double du = u - uc_, dv = v - vc_;
  for (size_t k = 0; k < amp_.size(); ++k) {
    const double th = ku_[k] * du + kv_[k] * dv + phase_[k];
    const double s = std::sin(th), c = std::cos(th);
    f += amp_[k] * s;
    const double ac = amp_[k] * c;
    fu += ac * ku_[k];
    fv += ac * kv_[k];
  }
  return {w * f, ru.ds * rv.s * f + w * fu, ru.s * rv.ds * f + w * fv};
}

ReliefField::Height2 ReliefField::height2(double u, double v) const {
  const Smooth ru = ramp(u, desc_.u0, desc_.u1, inv_margin_);
  const Smooth rv = ramp(v, desc_.v0, desc_.v1, inv_margin_);
  const double w = ru.s * rv.s;
  if (w == 0 && ru.dds * rv.s == 0 && ru.s * rv.dds == 0 && ru.ds * rv.ds == 0)
    return {0, 0, 0, 0, 0, 0};
  double f = 0, fu = 0, fv = 0, fuu = 0, fuv = 0, fvv = 0;
  const double du = u - uc_, dv = v - vc_;
  for (size_t k = 0; k < amp_.size(); ++k) {
    const double th = ku_[k] * du + kv_[k] * dv + phase_[k];
    const double s = std::sin(th), c = std::cos(th);
    const double as = amp_[k] * s, ac = amp_[k] * c;
    f += as;
    fu += ac * ku_[k];
    fv += ac * kv_[k];
    fuu -= as * ku_[k] * ku_[k];
    fuv -= as * ku_[k] * kv_[k];
    fvv -= as * kv_[k] * kv_[k];
  }
  const double wu = ru.ds * rv.s, wv = ru.s * rv.ds;
  const double wuu = ru.dds * rv.s, wuv = ru.ds * rv.ds, wvv = ru.s * rv.dds;
  return {w * f,
          wu * f + w * fu,
          wv * f + w * fv,
          wuu * f + 2 * wu * fu + w * fuu,
          wuv * f + wu * fv + wv * fu + w * fuv,
          wvv * f + 2 * wv * fv + w * fvv};
}

bool ReliefField::intersect(const Vec3& o, const Vec3& d, double tmin, double tmax, double& t_hit,
                            Vec3& normal) const {
  const double a = bounds_.amplitude;
  double ta = -std::numeric_limits<double>::infinity(), tb = -ta;
  if (!clipSlab(o.x, d.x, desc_.u0, desc_.u1, ta, tb) ||
      !clipSlab(o.y, d.y, desc_.v0, desc_.v1, ta, tb) ||
      !clipSlab(o.z, d.z, -a - 1e-12, a + 1e-12, ta, tb))
    return false;
  // The search never looks at tmax (only the answer is compared with it): the same ray then
  // gives the same bits whatever else was hit before, in any order of primitives.
  ta = std::max(ta, tmin);
  if (!(ta <= tb) || !(ta < tmax)) return false;

  const double d_uv = std::hypot(d.x, d.y);
  const double lip = std::fabs(d.z) + d_uv * bounds_.slope;  // |g'| <= lip
  const double curv = d_uv * d_uv * bounds_.curvature;       // |g''| <= curv
  struct G {
    double g, dg;
  };
  const auto eval = [&](double t) {
    const Height s = height(o.x + t * d.x, o.y + t * d.y);
    return G{o.z + t * d.z - s.h, d.z - (s.hu * d.x + s.hv * d.y)};
  };
  const auto finish = [&](double t) {
    if (!(t < tmax)) return false;
    const Height s = height(o.x + t * d.x, o.y + t * d.y);
    t_hit = t;
    normal = normalized(Vec3{-s.hu, -s.hv, 1});
    return true;
  };
  // Newton in [lo, hi], where g is monotone and g(lo), g(hi) have opposite signs.
  const auto solve = [&](double lo, double g_lo, double hi, G at) {
    double x = lo;
    for (int it = 0; it < 100; ++it) {
      double next = at.dg != 0 ? x - at.g / at.dg : 0.5 * (lo + hi);
      if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
      const G gn = eval(next);
      if (gn.g == 0) return finish(next);
      if ((gn.g > 0) == (g_lo > 0)) {
        lo = next;
        g_lo = gn.g;
      } else {
        hi = next;
      }
      const bool converged = std::fabs(next - x) <= 1e-14 * std::max(1.0, std::fabs(next)) ||
                             hi - lo <= 1e-14 * std::max(1.0, std::fabs(next));
      x = next;
      at = gn;
      if (converged) break;
    }
    return finish(x);
  };

  double t = ta;
  G cur = eval(t);
  const double tiny = 1e-13 * std::max(1.0, std::fabs(tb));
  for (int it = 0; it < 1000000; ++it) {
    if (cur.g == 0 && t > tmin) return finish(t);
    const double ag = std::fabs(cur.g);
    if (cur.g * cur.dg < 0 && cur.dg * cur.dg > 2 * curv * ag) {
      // One root in [t, t + 2 |g / g'|] (g' keeps its sign there and g changes sign).
      double hi = t + 2 * ag / std::fabs(cur.dg);
      G at_hi;
      if (hi >= tb) {
        hi = tb;
        at_hi = eval(hi);
        if (at_hi.g != 0 && (at_hi.g > 0) == (cur.g > 0)) return false;  // monotone: no root
      } else {
        at_hi = eval(hi);
      }
      if (at_hi.g == 0) return finish(hi);
      if ((at_hi.g > 0) != (cur.g > 0)) return solve(t, cur.g, hi, cur);
      // Rounding contradicts the bound: g is at rounding level here; take the closer end.
      if (ag <= 1e-12 || std::fabs(at_hi.g) <= 1e-12)
        return finish(ag <= std::fabs(at_hi.g) ? t : hi);
      t = hi;
      cur = at_hi;
      continue;
    }
    const double step = ag / lip;
    if (step < tiny) {
      if (t > tmin) return finish(t);  // a tangential touch
      t += tiny;
    } else {
      t += step;
    }
    if (t > tb) return false;
    cur = eval(t);
  }
  assert(false && "relief ray search did not end");
  return false;
}

double ReliefField::squaredDistanceAt(const Vec3& p, double u, double v) const {
  const double h = height(u, v).h;
  return (u - p.x) * (u - p.x) + (v - p.y) * (v - p.y) + (h - p.z) * (h - p.z);
}

// Projected Newton descent on D over the patch from (u, v), whose D is d_start. Newton's
// direction where D's Hessian is positive definite, the Gauss-Newton one (always a descent
// direction) elsewhere; variables at a patch border that the gradient pushes outwards stay there.
double ReliefField::descend(const Vec3& p, double& u, double& v, double d_now) const {
  for (int it = 0; it < 60; ++it) {
    const Height2 s = height2(u, v);
    const double r = s.h - p.z;
    const double gu = (u - p.x) + r * s.hu, gv = (v - p.y) + r * s.hv;  // grad D / 2
    const bool fix_u = (u <= desc_.u0 && gu > 0) || (u >= desc_.u1 && gu < 0);
    const bool fix_v = (v <= desc_.v0 && gv > 0) || (v >= desc_.v1 && gv < 0);
    double huu = 1 + s.hu * s.hu + r * s.huu, huv = s.hu * s.hv + r * s.huv,
           hvv = 1 + s.hv * s.hv + r * s.hvv;
    double su = 0, sv = 0;
    if (!fix_u && !fix_v) {
      double det = huu * hvv - huv * huv;
      if (!(huu > 0 && det > 0)) {
        huu = 1 + s.hu * s.hu;
        huv = s.hu * s.hv;
        hvv = 1 + s.hv * s.hv;
        det = huu * hvv - huv * huv;
      }
      su = -(hvv * gu - huv * gv) / det;
      sv = -(huu * gv - huv * gu) / det;
    } else if (!fix_u) {
      su = -gu / (huu > 0 ? huu : 1 + s.hu * s.hu);
    } else if (!fix_v) {
      sv = -gv / (hvv > 0 ? hvv : 1 + s.hv * s.hv);
    } else {
      break;
    }
    double alpha = 1;
    bool moved = false;
    for (int ls = 0; ls < 40; ++ls, alpha *= 0.5) {
      const double un = std::clamp(u + alpha * su, desc_.u0, desc_.u1);
      const double vn = std::clamp(v + alpha * sv, desc_.v0, desc_.v1);
      const double dn = squaredDistanceAt(p, un, vn);
      if (dn <= d_now) {
        const double moved_by = std::fabs(un - u) + std::fabs(vn - v);
        u = un;
        v = vn;
        moved = moved_by > 0;
        d_now = dn;
        if (moved_by <= 1e-14) moved = false;
        break;
      }
    }
    if (!moved) break;
  }
  return d_now;
}

double ReliefField::closestSquared(const Vec3& p, double upper_sq, double* at_u,
                                   double* at_v) const {
  const double u_lo = desc_.u0, u_hi = desc_.u1, v_lo = desc_.v0, v_hi = desc_.v1;
  double bu = std::clamp(p.x, u_lo, u_hi), bv = std::clamp(p.y, v_lo, v_hi);
  double best = descend(p, bu, bv, squaredDistanceAt(p, bu, bv));

  const double slope = bounds_.slope, curvature = bounds_.curvature;
  struct Cell {
    double lb, cu, cv, ru, rv;
    bool operator<(const Cell& o) const { return lb > o.lb; }  // min-heap on lb
  };
  std::vector<Cell> heap;
  // Pruning slack: a cell is dropped only if it cannot beat the best by more than this; it
  // keeps the distance error below 1e-9 m (D error / (2 d)) without chasing rounding noise.
  const auto slack = [](double bound) { return std::max(1e-24, 2e-9 * std::sqrt(bound)); };
  const auto lower_bound = [&](double cu, double cv, double ru, double rv, double& d_center) {
    const Height s = height(cu, cv);
    const double eu = cu - p.x, ev = cv - p.y, r = s.h - p.z;
    d_center = eu * eu + ev * ev + r * r;
    const double rad = std::hypot(ru, rv);
    // 1. p against a box holding the cell's surface.
    const double spread =
        std::min(slope * rad, std::fabs(s.hu) * ru + std::fabs(s.hv) * rv + 0.5 * curvature * rad * rad);
    const double gu = std::max(0.0, std::fabs(eu) - ru), gv = std::max(0.0, std::fabs(ev) - rv);
    const double gw = std::max(0.0, std::fabs(r) - spread);
    const double lb_box = gu * gu + gv * gv + gw * gw;
    // 2. Taylor: D(c + e) >= D(c) + grad D . e - Lambda / 2 |e|^2.
    const double du = 2 * (eu + r * s.hu), dv = 2 * (ev + r * s.hv);
    const double lambda = 2 * (1 + slope * slope + (std::fabs(r) + slope * rad) * curvature);
    const double lb_taylor =
        d_center - std::fabs(du) * ru - std::fabs(dv) * rv - 0.5 * lambda * rad * rad;
    return std::max(lb_box, lb_taylor);
  };

  double bound = std::min(best, upper_sq);
  const double reach = std::sqrt(bound);
  const double r_u0 = std::max(u_lo, p.x - reach), r_u1 = std::min(u_hi, p.x + reach);
  const double r_v0 = std::max(v_lo, p.y - reach), r_v1 = std::min(v_hi, p.y + reach);
  if (r_u0 <= r_u1 && r_v0 <= r_v1) {
    double dc;
    const Cell root{0, 0.5 * (r_u0 + r_u1), 0.5 * (r_v0 + r_v1), 0.5 * (r_u1 - r_u0),
                    0.5 * (r_v1 - r_v0)};
    Cell first = root;
    first.lb = lower_bound(root.cu, root.cv, root.ru, root.rv, dc);
    heap.push_back(first);
    // A hard cap keeps a pathological query (far from a very wrinkled patch) bounded; the
    // answer is then the best found, an upper bound. Queries near the surface need hundreds.
    for (int evals = 0; !heap.empty() && evals < 200000; ++evals) {
      std::pop_heap(heap.begin(), heap.end());
      const Cell c = heap.back();
      heap.pop_back();
      if (c.lb >= bound - slack(bound)) break;
      if (std::max(c.ru, c.rv) <= leaf_half_size_) {
        double u = c.cu, v = c.cv;
        const double d = descend(p, u, v, squaredDistanceAt(p, u, v));
        if (d < best) {
          best = d;
          bu = u;
          bv = v;
          bound = std::min(best, upper_sq);
        }
        continue;
      }
      // Split the longer side (both if they are about equal).
      const bool split_u = c.ru >= 0.5 * c.rv, split_v = c.rv >= 0.5 * c.ru;
      const int nu = split_u ? 2 : 1, nv = split_v ? 2 : 1;
      const double ru = c.ru / nu, rv = c.rv / nv;
      for (int iu = 0; iu < nu; ++iu)
        for (int iv = 0; iv < nv; ++iv) {
          const double cu = nu == 1 ? c.cu : c.cu + (iu == 0 ? -ru : ru);
          const double cv = nv == 1 ? c.cv : c.cv + (iv == 0 ? -rv : rv);
          double d_center;
          const double lb = lower_bound(cu, cv, ru, rv, d_center);
          if (d_center < best) {
            best = d_center;
            bu = cu;
            bv = cv;
            bound = std::min(best, upper_sq);
          }
          if (lb < bound - slack(bound)) {
            heap.push_back({lb, cu, cv, ru, rv});
            std::push_heap(heap.begin(), heap.end());
          }
        }
    }
  }
  if (at_u) *at_u = bu;
  if (at_v) *at_v = bv;
  return best;
}

}  // namespace meshfuse
