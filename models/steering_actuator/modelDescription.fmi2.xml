<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="steering_actuator"
  guid="{9e27c5d0-6b3f-4d18-b1a4-0c8f52e7a913}"
  description="Steering actuator: command u -> wheel angle y. Each doStep of dt with u held: saturation c = min(max(u, -y_max), y_max), rate limit r += min(max(c - r, -rate_max dt), rate_max dt) (INF: none), exact first-order lag y = r + (y - r) exp(-dt/tau) (tau = 0: y = r). With tau = 0 and rate_max = INF it is a pure saturation with direct feedthrough (y follows u at once); otherwise y is a state. ModelStructure declares the dependency of y on u for every parameter value (a superset)."
  generationTool="testbench"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="steering_actuator"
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
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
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
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated" description="Wheel angle (starts at y0); the saturated u at once when tau = 0 and rate_max = INF">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="u" valueReference="2" causality="input" variability="continuous" description="Commanded wheel angle (held over each step)">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="tau" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="Time constant of the first-order lag, &gt;= 0 (0: no lag)">
      <Real unit="s" start="0"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="rate_max" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="Largest rate of the rate-limited command, &gt; 0 (INF: no limit)">
      <Real unit="rad/s" start="INF"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="y_max" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="Saturation of the command, &gt; 0 (INF: none)">
      <Real unit="rad" start="INF"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="y0" valueReference="6" causality="parameter" variability="fixed" initial="exact" description="Initial wheel angle, within +-y_max">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="limited" valueReference="7" causality="local" variability="continuous" initial="calculated" description="The rate-limited command r (starts at y0)">
      <Real unit="rad"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="3" dependenciesKind="dependent"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="3 4 5 6 7"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
