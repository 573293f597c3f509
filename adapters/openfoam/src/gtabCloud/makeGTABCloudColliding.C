// GTABCloud for DPMFoam's cloud (basicKinematicCollidingCloud).
#include "basicKinematicCollidingCloud.H"
#include "GTABCloud.H"

makeCloudFunctionObjectType(GTABCloud, basicKinematicCollidingCloud);
