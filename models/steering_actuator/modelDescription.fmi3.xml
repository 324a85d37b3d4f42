<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="steering_actuator"
  instantiationToken="{9e27c5d0-6b3f-4d18-b1a4-0c8f52e7a913}"
  description="Steering actuator: command u -> wheel angle y. Each doStep of dt with u held: saturation c = min(max(u, -y_max), y_max), rate limit r += min(max(c - r, -rate_max dt), rate_max dt) (INF: none), exact first-order lag y = r + (y - r) exp(-dt/tau) (tau = 0: y = r). With tau = 0 and rate_max = INF it is a pure saturation with direct feedthrough (y follows u at once); otherwise y is a state. ModelStructure declares the dependency of y on u for every parameter value (a superset)."
  generationTool="testbench"
  variableNamingConvention="flat">

  <CoSimulation
    modelIdentifier="steering_actuator"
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
    <Float64 name="y" valueReference="1" causality="output" variability="continuous" initial="calculated" unit="rad" description="Wheel angle (starts at y0); the saturated u at once when tau = 0 and rate_max = INF"/>
    <Float64 name="u" valueReference="2" causality="input" variability="continuous" start="0" unit="rad" description="Commanded wheel angle (held over each step)"/>
    <Float64 name="tau" valueReference="3" causality="parameter" variability="fixed" start="0" unit="s" description="Time constant of the first-order lag, &gt;= 0 (0: no lag)"/>
    <Float64 name="rate_max" valueReference="4" causality="parameter" variability="fixed" start="INF" unit="rad/s" description="Largest rate of the rate-limited command, &gt; 0 (INF: no limit)"/>
    <Float64 name="y_max" valueReference="5" causality="parameter" variability="fixed" start="INF" unit="rad" description="Saturation of the command, &gt; 0 (INF: none)"/>
    <Float64 name="y0" valueReference="6" causality="parameter" variability="fixed" start="0" unit="rad" description="Initial wheel angle, within +-y_max"/>
    <Float64 name="limited" valueReference="7" causality="local" variability="continuous" initial="calculated" unit="rad" description="The rate-limited command r (starts at y0)"/>
  </ModelVariables>

  <ModelStructure>
    <Output valueReference="1" dependencies="2" dependenciesKind="dependent"/>
    <InitialUnknown valueReference="1" dependencies="2 3 4 5 6"/>
  </ModelStructure>

</fmiModelDescription>
