#version 450
// flowbench's observation pass on SAPIEN (envs/sapien_scene.py): the view-space position and the
// segmentation of each pixel, in one pass, with no lighting and no deferred or composite pass.
// The position is computed as SAPIEN's default shaders compute it, (view * model) * p, so the
// depth is theirs to the bit. The inputs are the vertex layout SAPIEN binds for every shader.

layout(set = 0, binding = 0) uniform CameraBuffer {
  mat4 viewMatrix;
  mat4 projectionMatrix;
  mat4 viewMatrixInverse;
  mat4 projectionMatrixInverse;
  float width;
  float height;
} cameraBuffer;

layout(set = 1, binding = 0) uniform ObjectTransformBuffer {
  mat4 modelMatrix;
} objectTransformBuffer;

layout(set = 1, binding = 1) uniform ObjectDataBuffer {
  uvec4 segmentation;
  float transparency;
  int shadeFlat;
} objectDataBuffer;

layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec2 uv;
layout(location = 3) in vec3 tangent;
layout(location = 4) in vec3 bitangent;

layout(location = 0) out vec4 viewPosition;
layout(location = 1) out flat uvec4 segment;
layout(location = 2) out vec2 texCoord;

void main() {
  mat4 modelView = cameraBuffer.viewMatrix * objectTransformBuffer.modelMatrix;
  viewPosition = modelView * vec4(position, 1);
  segment = objectDataBuffer.segmentation;
  texCoord = uv;
  gl_Position = cameraBuffer.projectionMatrix * viewPosition;
}
