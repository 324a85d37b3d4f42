<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="lead_vehicle"
  guid="{3c9b1e64-52d7-4f0a-a8e2-7d41c6b90f35}"
  description="Lead vehicle of the reference study: constant speed v in a constant lane, lead_x = x0 + v t, lead_y = y0, lead_v = v, computed in closed form from the time reached by each doStep (no inputs). The same motion as the Python lead (models/lead_vehicle.py) without its manoeuvres."
  generationTool="testbench"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="lead_vehicle"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="model.c"/>
      <File name="model_api.c"/>
      <File name="fmi2_api.c"/>
    </SourceFiles>
  </CoSimulation>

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
    <!-- index 1 -->
    <ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous" description="Simulation time">
      <Real unit="s"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="lead_x" valueReference="1" causality="output" variability="continuous" initial="calculated" description="Longitudinal position of the lead car, x0 + v t">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="lead_y" valueReference="2" causality="output" variability="continuous" initial="calculated" description="Lateral position of the lead car, y0">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="lead_v" valueReference="3" causality="output" variability="continuous" initial="calculated" description="Speed of the lead car, v">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="x0" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="Initial longitudinal position (the gap ahead of an ego car at x = 0)">
      <Real unit="m" start="50"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="y0" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="Lateral position (the right lane centre)">
      <Real unit="m" start="2.5"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="v" valueReference="6" causality="parameter" variability="fixed" initial="exact" description="Constant speed">
      <Real unit="m/s" start="20"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="5"/>
      <Unknown index="3" dependencies="6"/>
      <Unknown index="4" dependencies="7"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
