<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="kinematic_bicycle"
  instantiationToken="{6f1f3a52-8d0e-4b8a-9d1c-3b5a1c2e7f10}"
  description="Kinematic bicycle (single-track) model, eq. (2a-c): dx/dt = v cos(theta), dy/dt = v sin(theta), dtheta/dt = v/l tan(delta). Each doStep of dt takes n = ceil(dt/integration_step - 1e-9) equal classic RK4 substeps of dt/n with delta held. Model Exchange: states x, y, theta; no event indicators."
  generationTool="testbench"
  variableNamingConvention="flat">

  <ModelExchange
    modelIdentifier="kinematic_bicycle"
    needsExecutionTool="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUState="false"
    canSerializeFMUState="false"
    providesDirectionalDerivatives="false"
    providesAdjointDerivatives="false"
    needsCompletedIntegratorStep="false"
    providesEvaluateDiscreteStates="false"/>

  <CoSimulation
    modelIdentifier="kinematic_bicycle"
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
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Errors (always reported)"/>
    <Category name="logCalls" description="Every FMI call (only with debug logging on)"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="12" stepSize="0.01"/>

  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s" description="Simulation time"/>
    <Float64 name="x" valueReference="1" causality="output" variability="continuous" initial="calculated" unit="m" description="Longitudinal position of the rear axle (starts at x0)"/>
    <Float64 name="y" valueReference="2" causality="output" variability="continuous" initial="calculated" unit="m" description="Lateral position of the rear axle (starts at y0)"/>
    <Float64 name="theta" valueReference="3" causality="output" variability="continuous" initial="calculated" unit="rad" description="Heading relative to the road (starts at theta0)"/>
    <Float64 name="delta" valueReference="4" causality="input" variability="continuous" start="0" unit="rad" description="Front wheel angle relative to the rear wheel (held over each step)"/>
    <Float64 name="v" valueReference="5" causality="parameter" variability="fixed" start="30" unit="m/s" description="Constant speed"/>
    <Float64 name="l" valueReference="6" causality="parameter" variability="fixed" start="4.7" unit="m" description="Wheel base (vehicle length in the study), must be &gt; 0"/>
    <Float64 name="x0" valueReference="7" causality="parameter" variability="fixed" start="0" unit="m" description="Initial x"/>
    <Float64 name="y0" valueReference="8" causality="parameter" variability="fixed" start="2.5" unit="m" description="Initial y (centre of the right lane)"/>
    <Float64 name="theta0" valueReference="9" causality="parameter" variability="fixed" start="0" unit="rad" description="Initial heading"/>
    <Float64 name="integration_step" valueReference="10" causality="parameter" variability="fixed" start="0.001" unit="s" description="Largest internal RK4 step; a communication step dt is split into ceil(dt/integration_step - 1e-9) equal substeps"/>
    <Float64 name="fail_at_time" valueReference="11" causality="parameter" variability="tunable" start="-1" unit="s" description="Test only (fault injection): fmi3DoStep returns fmi3Error when its communication point t &gt;= fail_at_time (Model Exchange: fmi3GetContinuousStateDerivatives does once time &gt; fail_at_time); negative means never"/>
    <Float64 name="der(x)" valueReference="12" causality="local" variability="continuous" initial="calculated" derivative="1" unit="m/s" description="Model Exchange: dx/dt = v cos(theta)"/>
    <Float64 name="der(y)" valueReference="13" causality="local" variability="continuous" initial="calculated" derivative="2" unit="m/s" description="Model Exchange: dy/dt = v sin(theta)"/>
    <Float64 name="der(theta)" valueReference="14" causality="local" variability="continuous" initial="calculated" derivative="3" unit="rad/s" description="Model Exchange: dtheta/dt = v/l tan(delta)"/>
  </ModelVariables>

  <!-- The outputs are the continuous states: in Model Exchange each depends on its own state
       only, in Co-Simulation on no input at the same communication point. -->
  <ModelStructure>
    <Output valueReference="1" dependencies="1"/>
    <Output valueReference="2" dependencies="2"/>
    <Output valueReference="3" dependencies="3"/>
    <ContinuousStateDerivative valueReference="12" dependencies="3"/>
    <ContinuousStateDerivative valueReference="13" dependencies="3"/>
    <ContinuousStateDerivative valueReference="14" dependencies="4"/>
    <InitialUnknown valueReference="1" dependencies="7"/>
    <InitialUnknown valueReference="2" dependencies="8"/>
    <InitialUnknown valueReference="3" dependencies="9"/>
    <InitialUnknown valueReference="12" dependencies="5 9"/>
    <InitialUnknown valueReference="13" dependencies="5 9"/>
    <InitialUnknown valueReference="14" dependencies="4 5 6"/>
  </ModelStructure>

</fmiModelDescription>
