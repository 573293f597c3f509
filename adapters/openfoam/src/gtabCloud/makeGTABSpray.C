// sprayFoam's cloud (basicSprayCloud): the GTAB breakup model and the GTABCarrier
// cloud function that gives it the carrier's k and epsilon.
#include "basicSprayCloud.H"
#include "GTAB.H"
#include "GTABCarrier.H"

makeBreakupModelType(GTAB, basicSprayCloud);

// The macro for cloud functions would redefine the breakup macro's typedef.
typedef Foam::basicSprayCloud::kinematicCloudType kinematicCloudType_GTAB;
defineNamedTemplateTypeNameAndDebug(Foam::GTABCarrier<kinematicCloudType_GTAB>, 0);
Foam::CloudFunctionObject<kinematicCloudType_GTAB>::
    adddictionaryConstructorToTable<Foam::GTABCarrier<kinematicCloudType_GTAB>>
        addGTABCarrierbasicSprayCloudConstructorToTable_;
