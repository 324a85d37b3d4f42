<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="kinematic_bicycle"
  guid="{6f1f3a52-8d0e-4b8a-9d1c-3b5a1c2e7f10}"
  description="Kinematic bicycle (single-track) model, eq. (2a-c): dx/dt = v cos(theta), dy/dt = v sin(theta), dtheta/dt = v/l tan(delta). Each doStep of dt takes n = ceil(dt/integration_step - 1e-9) equal classic RK4 substeps of dt/n with delta held. Model Exchange: states x, y, theta; no event indicators."
  generationTool="testbench"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <ModelExchange
    modelIdentifier="kinematic_bicycle"
    needsExecutionTool="false"
    completedIntegratorStepNotNeeded="true"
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
  </ModelExchange>

  <CoSimulation
    modelIdentifier="kinematic_bicycle"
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
    <ScalarVariable name="x" valueReference="1" causality="output" variability="continuous" initial="calculated" description="Longitudinal position of the rear axle (starts at x0)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="y" valueReference="2" causality="output" variability="continuous" initial="calculated" description="Lateral position of the rear axle (starts at y0)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="theta" valueReference="3" causality="output" variability="continuous" initial="calculated" description="Heading relative to the road (starts at theta0)">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="delta" valueReference="4" causality="input" variability="continuous" description="Front wheel angle relative to the rear wheel (held over each step)">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="v" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="Constant speed">
      <Real unit="m/s" start="30"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="l" valueReference="6" causality="parameter" variability="fixed" initial="exact" description="Wheel base (vehicle length in the study), must be &gt; 0">
      <Real unit="m" start="4.7"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="x0" valueReference="7" causality="parameter" variability="fixed" initial="exact" description="Initial x">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="y0" valueReference="8" causality="parameter" variability="fixed" initial="exact" description="Initial y (centre of the right lane)">
      <Real unit="m" start="2.5"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="theta0" valueReference="9" causality="parameter" variability="fixed" initial="exact" description="Initial heading">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="integration_step" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="Largest internal RK4 step; a communication step dt is split into ceil(dt/integration_step - 1e-9) equal substeps">
      <Real unit="s" start="0.001"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="fail_at_time" valueReference="11" causality="parameter" variability="tunable" initial="exact" description="Test only (fault injection): fmi2DoStep returns fmi2Error when its communication point t &gt;= fail_at_time (Model Exchange: fmi2GetDerivatives does once time &gt; fail_at_time); negative means never">
      <Real unit="s" start="-1"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="der(x)" valueReference="12" causality="local" variability="continuous" initial="calculated" description="Model Exchange: dx/dt = v cos(theta)">
      <Real unit="m/s" derivative="2"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="der(y)" valueReference="13" causality="local" variability="continuous" initial="calculated" description="Model Exchange: dy/dt = v sin(theta)">
      <Real unit="m/s" derivative="3"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="der(theta)" valueReference="14" causality="local" variability="continuous" initial="calculated" description="Model Exchange: dtheta/dt = v/l tan(delta)">
      <Real unit="rad/s" derivative="4"/>
    </ScalarVariable>
  </ModelVariables>

  <!-- The outputs are the continuous states: in Model Exchange each depends on its own state
       only, in Co-Simulation on no input at the same communication point. -->
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="2"/>
      <Unknown index="3" dependencies="3"/>
      <Unknown index="4" dependencies="4"/>
    </Outputs>
    <Derivatives>
      <Unknown index="13" dependencies="4"/>
      <Unknown index="14" dependencies="4"/>
      <Unknown index="15" dependencies="5"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="2" dependencies="8"/>
      <Unknown index="3" dependencies="9"/>
      <Unknown index="4" dependencies="10"/>
      <Unknown index="13" dependencies="6 10"/>
      <Unknown index="14" dependencies="6 10"/>
      <Unknown index="15" dependencies="5 6 7"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
