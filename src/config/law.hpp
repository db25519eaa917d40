#pragma once
// One conversion from a configured contact law ([contact], [floor], [tube], a [[walls]] table) to
// the engine's ContactParams, field by field by name, for the runner and the analysis alike.
#include "config/config.hpp"
#include "physics/contact_law.hpp"

namespace rodpile {

/// The ContactParams of a config table with the keys kn, kt, cn, ct, mu, gamma, and where it has
/// them clip_normal and coulomb_rule (else the defaults: clipped, the spring rule).
template <class Law>
ContactParams law_params(const Law& c) {
  ContactParams p;
  p.kn = c.kn;
  p.kt = c.kt;
  p.cn = c.cn;
  p.ct = c.ct;
  p.mu = c.mu;
  p.gamma = c.gamma;
  if constexpr (requires { c.clip_normal; }) {
    p.clip_normal = c.clip_normal;
    p.coulomb = coulomb_rule_named(c.coulomb_rule);
  }
  return p;
}

}  // namespace rodpile
