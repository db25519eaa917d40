#pragma once
// One evaluated contact, as the analysis and the contact dumps see it.
#include <cstdint>
#include <vector>

#include "core/vec3.hpp"

namespace rodpile {

struct ContactRecord {
  std::int64_t id_i = 0;   ///< stable id of rod i
  std::int64_t id_j = -1;  ///< stable id of rod j; < 0 for a wall: -1 - wall id (-1: the floor)
  int cap = -1;  ///< wall contacts: the site of rod i (0: the cap at s=-l/2, 1: at +l/2, 2-5: a plate's edge)
  Vec3 point;    ///< contact point (midway in the overlap), wrapped coordinates [d]
  Vec3 normal;   ///< unit normal from j (or the wall) to i (floor: +z)
  double overlap = 0;       ///< delta = d - r > 0 [d]
  double s_i = 0, s_j = 0;  ///< arclength of the closest backbone points from the rod centres [d]
  Vec3 fn;                  ///< normal force on i [k_n d]
  Vec3 ft;                  ///< tangential force on i [k_n d]
  Vec3 xi;                  ///< tangential spring (history) [d]
  bool sliding = false;     ///< Coulomb cap active (last step)
  bool spring_cap =
      false;             ///< the trial spring alone over the cap (sliding without it: damping over the cap)
  bool opening = false;  ///< f_n <= 0: a separating contact (zero cap)
  double slip = 0;       ///< slip since the last slip-window reset or since the contact formed [d]
  bool end_i = false;    ///< closest point at a backbone end of i (an "end contact" for i)
  bool end_j = false;    ///< same for j
};

using ContactList = std::vector<ContactRecord>;

/// ContactRecord::id_j of a contact with the wall of this id (the floor, id 0: -1).
inline std::int64_t wall_contact_id(int wall_id) { return -1 - static_cast<std::int64_t>(wall_id); }
/// The wall id of a wall contact (id_j < 0).
inline int contact_wall_id(const ContactRecord& c) { return static_cast<int>(-1 - c.id_j); }
inline bool is_wall_contact(const ContactRecord& c) { return c.id_j < 0; }
inline bool is_floor_contact(const ContactRecord& c) { return c.id_j == -1; }

}  // namespace rodpile
