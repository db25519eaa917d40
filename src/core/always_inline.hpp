#pragma once
// Forced inlining for the few hot helpers whose call would cost more than their body (the pair
// evaluation and the four-lane operators: as calls, their results travel through memory).
#if defined(__GNUC__)
#define RODPILE_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define RODPILE_ALWAYS_INLINE inline
#endif
