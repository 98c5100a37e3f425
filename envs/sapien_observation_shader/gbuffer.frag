#version 450
// See gbuffer.vert. "Position" is the view-space point, with 1 as its fourth channel where
// something was drawn (0, the target's clear value, elsewhere); "Segmentation" the object's ids.

// The material set, which SAPIEN binds for every object drawn: only its colour's alpha is read
// here (a transparent surface is not drawn).
layout(set = 2, binding = 0) uniform MaterialBuffer {
  vec4 emission;
  vec4 baseColor;
  float fresnel;
  float roughness;
  float metallic;
  float transmission;
  float ior;
  float transmissionRoughness;
  int textureMask;
  int padding1;
  vec4 textureTransforms[6];
} materialBuffer;
layout(set = 2, binding = 1) uniform sampler2D colorTexture;
layout(set = 2, binding = 2) uniform sampler2D roughnessTexture;
layout(set = 2, binding = 3) uniform sampler2D normalTexture;
layout(set = 2, binding = 4) uniform sampler2D metallicTexture;
layout(set = 2, binding = 5) uniform sampler2D emissionTexture;

// The scene's lights (set 3), likewise unread.
struct PointLight {
  vec4 position;
  vec4 emission;
};
struct DirectionalLight {
  vec4 direction;
  vec4 emission;
};
struct SpotLight {
  vec4 position;
  vec4 direction;
  vec4 emission;
};
layout(set = 3, binding = 0) uniform SceneBuffer {
  vec4 ambientLight;
  DirectionalLight directionalLights[3];
  SpotLight spotLights[10];
  PointLight pointLights[10];
  SpotLight texturedLights[1];
} sceneBuffer;

layout(location = 0) in vec4 viewPosition;
layout(location = 1) in flat uvec4 segment;
layout(location = 2) in vec2 texCoord;

// SAPIEN's cameras require a "Color" target; it stays black here (RGB comes from a camera with
// SAPIEN's default shaders).
layout(location = 0) out vec4 outColor;
layout(location = 1) out vec4 outPosition;
layout(location = 2) out uvec4 outSegmentation;

void main() {
  // A fully transparent surface (its colour, or its colour texture's texel, at alpha 0) is not
  // drawn, as SAPIEN's default shaders do not draw it: it must not appear in depth or labels.
  float alpha = materialBuffer.baseColor.a;
  if ((materialBuffer.textureMask & 1) != 0) {
    vec4 t = materialBuffer.textureTransforms[0];
    alpha = texture(colorTexture, texCoord * t.zw + t.xy).a;
  }
  if (alpha == 0) {
    discard;
  }
  outColor = vec4(0, 0, 0, 1);
  // SAPIEN blends its colour targets by their alpha: 1 keeps the point as it is.
  outPosition = vec4(viewPosition.xyz, 1);
  outSegmentation = segment;
}
