// The motion callback's two functions (the course's assignments 3 and 4), in a header of their own
// so that the grader's driver, which includes every .h, finds them.
#ifndef MOTION_H
#define MOTION_H

#include "rigtform.h"

// The frame with the object's origin and the eye's axes: transFact(O) linFact(E).
inline RigTForm makeMixedFrame(const RigTForm& objRbt, const RigTForm& eyeRbt) {
  return transFact(objRbt) * linFact(eyeRbt);
}

// M applied to O with respect to the frame A: A M A^-1 O.
inline RigTForm doMtoOwrtA(const RigTForm& M, const RigTForm& O, const RigTForm& A) {
  return A * M * inv(A) * O;
}

#endif
