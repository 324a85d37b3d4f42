<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="lead_vehicle"
  instantiationToken="{3c9b1e64-52d7-4f0a-a8e2-7d41c6b90f35}"
  description="Lead vehicle of the reference study: constant speed v in a constant lane, lead_x = x0 + v t, lead_y = y0, lead_v = v, computed in closed form from the time reached by each doStep (no inputs). The same motion as the Python lead (models/lead_vehicle.py) without its manoeuvres."
  generationTool="testbench"
  variableNamingConvention="flat">

  <CoSimulation
    modelIdentifier="lead_vehicle"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUState="false"
    canSerializeFMUState="false"
    providesDirectionalDerivatives="false"
    providesAdjointDerivatives="false"
    hasEventMode="false"
    providesIntermediateUpdate="false"
    mightReturnEarlyFromDoStep="false"
    canReturnEarlyAfterIntermediateUpdate="false"
    maxOutputDerivativeOrder="0"/>

  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Errors (always reported)"/>
    <Category name="logCalls" description="Every FMI call (only with debug logging on)"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="12" stepSize="0.01"/>

  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s" description="Simulation time"/>
    <Float64 name="lead_x" valueReference="1" causality="output" variability="continuous" initial="calculated" unit="m" description="Longitudinal position of the lead car, x0 + v t"/>
    <Float64 name="lead_y" valueReference="2" causality="output" variability="continuous" initial="calculated" unit="m" description="Lateral position of the lead car, y0"/>
    <Float64 name="lead_v" valueReference="3" causality="output" variability="continuous" initial="calculated" unit="m/s" description="Speed of the lead car, v"/>
    <Float64 name="x0" valueReference="4" causality="parameter" variability="fixed" start="50" unit="m" description="Initial longitudinal position (the gap ahead of an ego car at x = 0)"/>
    <Float64 name="y0" valueReference="5" causality="parameter" variability="fixed" start="2.5" unit="m" description="Lateral position (the right lane centre)"/>
    <Float64 name="v" valueReference="6" causality="parameter" variability="fixed" start="20" unit="m/s" description="Constant speed"/>
  </ModelVariables>

  <ModelStructure>
    <Output valueReference="1" dependencies=""/>
    <Output valueReference="2" dependencies=""/>
    <Output valueReference="3" dependencies=""/>
    <InitialUnknown valueReference="1" dependencies="4"/>
    <InitialUnknown valueReference="2" dependencies="5"/>
    <InitialUnknown valueReference="3" dependencies="6"/>
  </ModelStructure>

</fmiModelDescription>
